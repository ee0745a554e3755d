"""Residual analysis and the ranking of candidate effects.

Analysis: per-channel NRMSE, Welch spectrum, whiteness (autocorrelation
outside the 95 % band) and cross-correlation with the inputs.

Ranking: every effect of :data:`~lagrange_gen.identify.effects.KINDS` at every
site (each element; each group of elements that share their parameters, as
one shared effect; each coordinate for loads, and a load at a point that moves
several coordinates; each measured output channel) is scored by a linearised
regression, through the kinds' hooks only (no kind is named here).  One batched
simulation of a *scoring model* (the fitted model plus all candidates at zero
amplitude) gives the output sensitivity to each candidate's amplitude; the
residual is regressed on it together with the sensitivities to the existing
free parameters and initial states (a missing effect biases them).  The score
is the fraction of the residual's sum of squares explained.  An F test on the
residual whitened by an autoregressive noise model (prediction error,
:mod:`.noise`), corrected over the sites of the candidate's own kind (and, for
harmonic loads and flexible modes, over the frequencies scanned) but never over
the other kinds, says whether the gain beats chance; a sign that is physically
impossible (negative friction, damping, clearance stiffness) rejects it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal, stats

from lagrange_gen.identify.effects import KINDS, Candidate, SiteStats, unique_label
from lagrange_gen.identify.effects.harmonic_force import line_ratio
from lagrange_gen.identify.fit import FitResult, Setup
from lagrange_gen.identify.noise import NoiseModel, f_test

__all__ = ["analyse", "Scored", "score_candidates", "effective_samples", "residual_peak", "refit_test",
           "noise_variance", "noise_rss", "line_ratio",
           "line_frequency", "strongest_line", "input_coherence",
           "family_sizes"]

#: significance level of the F test (after the Bonferroni correction)
ALPHA = 1e-3
#: an effect (or another reconstruction of the inputs) must remove at least this share of the residual sum of
#: squares beyond the noise estimate (second differences of the residual, :func:`noise_variance`): the
#: ``material`` gate (:mod:`.gates`) and :func:`~.holdout.intersample_candidate`
MIN_SHARE = 0.2


def noise_variance(e: np.ndarray) -> float:
    """Variance of the white measurement noise in a residual series, from its second differences.

    ``var(e[k+1] - 2 e[k] + e[k-1]) = 6 sigma^2`` for white noise, while a smooth model error
    (well below the Nyquist frequency) is nearly removed by the differencing.  Capped at the
    residual's own variance.
    """
    if e.size < 8:
        return float(np.var(e))
    d2 = e[2:] - 2 * e[1:-1] + e[:-2]
    return float(min(np.mean(d2 ** 2) / 6.0, np.var(e)))


def noise_rss(setup: Setup, r: np.ndarray) -> tuple[float, dict]:
    """Sum of squares the measurement noise alone accounts for in weighted residual ``r``.

    Returns ``(rss_noise, {channel: noise std in weighted units})`` (records pooled per channel).
    """
    per: dict = {c: [] for c in setup.channels}
    tot = 0.0
    for b in _blocks(setup, r):
        for i, c in enumerate(setup.channels):
            v = noise_variance(b[i])
            per[c].append((v, b.shape[1]))
            tot += v * b.shape[1]
    sig = {c: float(np.sqrt(sum(v * n for v, n in x) / max(sum(n for _, n in x), 1))) for c, x in per.items()}
    return float(tot), sig


def effective_samples(e: np.ndarray, max_lag: int | None = None) -> float:
    """Effective number of independent samples of a series from its autocorrelation (Bartlett).

    ``n / (1 + 2 sum rho_k)``, summed up to the first non-positive autocorrelation
    (at most ``max_lag``, default a tenth of the series).
    """
    e = e - e.mean()
    n = e.size
    if max_lag is None:
        max_lag = max(n // 10, 1)
    if n < 4 or not np.any(e):
        return float(n)
    f = np.fft.rfft(e, 2 * n)
    ac = np.fft.irfft(f * np.conj(f))[: min(max_lag, n - 1) + 1]
    ac = ac / ac[0]
    s = 0.0
    for k in range(1, ac.size):
        if ac[k] <= 0:
            break
        s += ac[k]
    return float(n / (1.0 + 2.0 * s))


def _blocks(setup: Setup, r: np.ndarray) -> list[np.ndarray]:
    """Split a stacked weighted residual into (channels, N) blocks per record."""
    out, off, nch = [], 0, len(setup.channels)
    for rec in setup.records:
        N = rec.t.size
        out.append(r[off: off + nch * N].reshape(nch, N))
        off += nch * N
    return out


def _neff(setup: Setup, r: np.ndarray) -> float:
    return float(sum(effective_samples(b[i]) for b in _blocks(setup, r) for i in range(b.shape[0])))


def analyse(setup: Setup, res: FitResult) -> dict:
    """Residual diagnostics of a fit.

    Returns
    -------
    dict
        ``nrmse``, ``nrmse_total``, ``spectrum`` ({channel: (f, Pxx)} of the first record),
        ``whiteness`` ({channel: fraction of lags 1..50 outside the 95 % band}),
        ``xcorr`` ({channel: {input: max |rho| over lags -50..50}}), ``xcorr_bound``.
    """
    rec = setup.records[0]
    blk = _blocks(setup, res.residual)[0]
    fs = 1.0 / float(np.median(np.diff(rec.t)))
    N = rec.t.size
    spec, white, xc = {}, {}, {}
    band = 1.96 / np.sqrt(N)
    for i, c in enumerate(setup.channels):
        e = blk[i] * setup.scales[c]
        f, P = signal.welch(e, fs=fs, nperseg=min(N, 1024))
        spec[c] = (f, P)
        ee = e - e.mean()
        F = np.fft.rfft(ee, 2 * N)
        ac = np.fft.irfft(F * np.conj(F))[:51] / max(ee @ ee, 1e-300)
        white[c] = float(np.mean(np.abs(ac[1:]) > band))
        xc[c] = {}
        for name, u in setup.trials[0].inputs.items():  # the inputs as reconstructed (multi-rate: filled)
            uu = u - u.mean()
            den = np.sqrt(max(ee @ ee, 1e-300) * max(uu @ uu, 1e-300))
            full = signal.correlate(ee, uu, "full", method="fft") / den
            mid = N - 1
            xc[c][name] = float(np.max(np.abs(full[mid - 50: mid + 51])))
    return {"nrmse": res.nrmse, "nrmse_total": res.nrmse_total, "spectrum": spec, "whiteness": white,
            "xcorr": xc, "xcorr_bound": float(band)}


def residual_peak(setup: Setup, res: FitResult) -> dict | None:
    """The strongest spectral line of the residual that the inputs do not explain.

    The line is located on the channels' summed Hann periodogram (8x zero-padded) and its
    frequency refined by :func:`line_frequency`, so it does not depend on where the line falls
    between the record's frequency bins.

    Returns ``{'frequency', 'ratio' (peak/median of the periodogram), 'coherence'
    (largest coherence with an input there), 'coherence_level' (the level it must reach,
    :func:`input_coherence`), 'bins', 'explained' (an input explains it: coherence at or
    above its level, an input's own line there, or a harmonic of a periodic input),
    'explained_by' (why)}`` or None.
    """
    k = int(np.argmax([r.t.size for r in setup.records]))
    rec = setup.records[k]
    blk = _blocks(setup, res.residual)[k]
    N = rec.t.size
    if N < 64:
        return None
    fs = 1.0 / float(np.median(np.diff(rec.t)))
    line = strongest_line(blk, fs)
    if line is None:
        return None
    freq, ratio = line
    trial = setup.trials[k]  # the inputs as reconstructed (multi-rate: filled)
    coh, coh_crit = input_coherence(blk, list(trial.inputs.values()), fs, freq)
    # an input with a line spectrum explains the residual at its lines and at their multiples
    # (a periodic input drives the missing physics, whatever it is, at the harmonics of its period)
    T = float(rec.t[-1] - rec.t[0])
    lines = input_lines(trial, fs)
    tol = 0.5 / T
    hit = None
    for name, (fl, f0) in lines.items():
        near = [x for x in fl if abs(x - freq) < tol]
        if near:
            hit = f"{name} has its own spectral line at {near[0]:.3f} Hz"
            break
        if f0 is not None:
            n = max(int(round(freq / f0)), 1)
            if abs(freq - n * f0) < tol:
                hit = (f"{name} is periodic (fundamental {f0:.4f} Hz) and {freq:.3f} Hz is its harmonic {n} "
                       f"({n * f0:.3f} Hz)")
                break
    return {"frequency": freq, "ratio": ratio, "coherence": coh, "coherence_level": coh_crit, "bins": int(N // 2),
            "explained": bool(hit is not None or coh >= coh_crit), "explained_by": hit or ""}


def strongest_line(x, fs: float) -> tuple[float, float] | None:
    """The strongest spectral line of one series or several (rows sharing it): ``(frequency, ratio)``.

    Located on the rows' summed Hann periodogram, 8x zero-padded, between 3 resolution bins
    (``3 fs / N``) and 0.45 ``fs``; refined by :func:`line_frequency`.  ``ratio`` is the peak
    over the median of the periodogram in that band.  None for fewer than 64 samples.
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    N = x.shape[1]
    if N < 64:
        return None
    pad = 8 * N
    win = np.hanning(N)
    P = np.sum(np.abs(np.fft.rfft((x - x.mean(axis=1, keepdims=True)) * win, pad, axis=1)) ** 2, axis=0)
    f = np.fft.rfftfreq(pad, 1.0 / fs)
    lo = max(int(np.ceil(3 * pad / N)), 1)
    hi = int(0.9 * P.size)
    if hi <= lo + 8:
        return None
    i = lo + int(np.argmax(P[lo:hi]))
    return line_frequency(x, fs, float(f[i])), float(P[i] / np.median(P[lo:hi]))


def _line_power(x: np.ndarray, fs: float, freq: float, win: np.ndarray) -> float:
    """Summed power of the Hann-windowed DTFT of the rows of ``x`` at ``freq`` (any frequency, not a bin)."""
    n = np.arange(x.shape[1])
    e = np.exp(-2j * np.pi * freq / fs * n) * win
    return float(np.sum(np.abs(x @ e) ** 2))


def line_frequency(x, fs: float, f_coarse: float) -> float:
    """Frequency of the spectral line of ``x`` near ``f_coarse``: the maximum of its windowed DTFT.

    ``x`` is one series or several (rows, e.g. channels, sharing the line). The Hann-windowed
    discrete-time Fourier transform ``X(f) = sum_n w_n x_n exp(-2 pi i f n / fs)`` is evaluated at
    any frequency, not on the record's bin grid ``k fs / N``, and ``sum_rows |X(f)|^2`` is
    maximised (bounded Brent search) within one bin of the 8x zero-padded periodogram
    (``fs / (8 N)``) around ``f_coarse``, its peak there. For one sinusoid in white noise, far
    from other lines, this is the least-squares (maximum-likelihood) frequency up to the
    window's weighting; its error falls as ``N^-1.5`` and does not depend on whether the line
    lies on a bin or between two.

    Parameters
    ----------
    x : ndarray, shape (N,) or (rows, N)
        The series (their means are removed).
    fs : float
        Sampling rate [Hz].
    f_coarse : float
        Peak of the 8x zero-padded Hann periodogram [Hz].

    Returns
    -------
    float
        The refined frequency [Hz].
    """
    from scipy.optimize import minimize_scalar

    x = np.atleast_2d(np.asarray(x, dtype=float))
    x = x - x.mean(axis=1, keepdims=True)
    N = x.shape[1]
    if N < 8 or not np.all(np.isfinite(x)):
        return float(f_coarse)
    win = np.hanning(N)
    step = fs / (8.0 * N)
    lo, hi = max(f_coarse - step, step), min(f_coarse + step, 0.5 * fs - step)
    if not hi > lo:
        return float(f_coarse)
    sol = minimize_scalar(lambda fr: -_line_power(x, fs, fr, win), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-4 * step})
    best = float(sol.x)
    if _line_power(x, fs, f_coarse, win) > _line_power(x, fs, best, win):
        best = float(f_coarse)
    return best


#: a residual line is coherent with an input (so the input explains it) when the largest coherence
#: there reaches the level a chance coherence exceeds with probability COHERENCE_ALPHA (over every
#: input, channel and neighbouring bin examined), and at least COHERENCE_MIN
COHERENCE_ALPHA = 1e-3
COHERENCE_MIN = 0.5
#: Welch segments for the coherence: at most this long, and at least COHERENCE_SEGMENTS of them
COHERENCE_NPERSEG = 1024
COHERENCE_SEGMENTS = 8


def input_coherence(blocks, inputs: list, fs: float, freq: float) -> tuple[float, float]:
    """Largest magnitude-squared coherence between a residual's channels and the inputs at ``freq``.

    Welch estimate, Hann segments of ``min(1024, N / 8)`` samples (50 % overlap), so that at least
    :data:`COHERENCE_SEGMENTS` segments are averaged: with one segment (a 1024-sample segment on a
    1000-sample record) every coherence is 1, and with few, chance coherences are large. The
    estimate over ``K`` independent segments of unrelated signals exceeds ``c`` with probability
    ``(1 - c)^(K - 1)``; the level returned is the ``c`` that chance exceeds with probability
    :data:`COHERENCE_ALPHA` over all the pairs and bins looked at (``K`` counted as the
    non-overlapping segments), and at least :data:`COHERENCE_MIN`.

    Returns
    -------
    (coherence, level) : tuple of float
    """
    blocks = [np.asarray(b, dtype=float) for b in blocks]
    N = blocks[0].size if blocks else 0
    used = [np.asarray(u, dtype=float) for u in inputs if np.std(u) > 0]
    nper = int(min(COHERENCE_NPERSEG, max(N // COHERENCE_SEGMENTS, 16), N))
    coh, tests = 0.0, 0
    for u in used:
        for b in blocks:
            fc, C = signal.coherence(b, u, fs=fs, nperseg=nper)
            j = int(np.argmin(np.abs(fc - freq)))
            sel = C[max(j - 1, 0): j + 2]
            tests += sel.size
            coh = max(coh, float(np.nan_to_num(sel).max()))
    K = max(N // max(nper, 1), 2)
    level = 1.0 - (COHERENCE_ALPHA / max(tests, 1)) ** (1.0 / (K - 1))
    return coh, float(max(level, COHERENCE_MIN))


def input_lines(rec, fs: float, ratio: float = 100.0) -> dict:
    """Spectral lines of each input and, when they form a harmonic series, its fundamental.

    ``rec`` has ``t`` and complete ``inputs`` (a :class:`~lagrange_gen.identify.sim.TrialInputs`).

    A line is a local maximum of the (Hann-windowed, 8x zero-padded) periodogram more than
    ``ratio`` times the median of the periodogram within 2 Hz (at least 50 resolution
    bins) around it.  The fundamental is the largest ``f0`` (a line divided by 1..6) of
    which at least 80 % of the ten strongest lines, and at least three, are multiples.

    Returns
    -------
    dict
        ``{input name: (line frequencies, fundamental or None)}`` for inputs with lines.
    """
    N = rec.t.size
    T = float(rec.t[-1] - rec.t[0])
    win = np.hanning(N)
    pad = 8 * N
    f = np.fft.rfftfreq(pad, 1.0 / fs)
    df = f[1] - f[0]
    half = max(int(2.0 / df), int(50 * pad / N))
    out = {}
    for name, u in rec.inputs.items():
        if np.std(u) == 0:
            continue
        P = np.abs(np.fft.rfft((u - u.mean()) * win, pad)) ** 2
        lo = int(np.ceil(1.5 * pad / N))
        cand = np.flatnonzero((P[lo + 1:-1] > P[lo:-2]) & (P[lo + 1:-1] >= P[lo + 2:])) + lo + 1
        cand = cand[np.argsort(P[cand])[::-1][:200]]
        fl, pw = [], []
        for k in cand:
            med = np.median(P[max(k - half, 0): k + half])
            if P[k] > ratio * max(med, 1e-300) and all(abs(f[k] - x) > 1.0 / T for x in fl):
                fl.append(float(f[k]))
                pw.append(float(P[k]))
        if not fl:
            continue
        top = [x for _, x in sorted(zip(pw, fl), reverse=True)[:10]]
        f0 = None
        if len(top) >= 3:
            tol = 0.5 / T
            for cand0 in sorted({x / n for x in top[:3] for n in range(1, 7)}, reverse=True):
                if cand0 < 2.0 / T:
                    continue
                hits = sum(abs(x - round(x / cand0) * cand0) < tol and round(x / cand0) >= 1 for x in top)
                if hits >= max(3, 0.8 * len(top)):
                    f0 = float(cand0)
                    break
        out[name] = (sorted(fl), f0)
    return out


@dataclass
class Scored:
    """A candidate with its linearised score and test.

    Attributes
    ----------
    cand : Candidate
        The effect at its site (``init`` holds the regression estimates).
    score : float
        Fraction of the residual sum of squares explained (with parameter corrections).
    p_value : float
        Bonferroni-corrected p-value of the F test against chance.
    physical : bool
        False when the estimate has an impossible sign.
    evidence : str
        What in the residual supports it.
    """

    cand: Candidate
    score: float
    p_value: float
    physical: bool
    evidence: str
    fstat: float = 0.0
    n_eff: float = 0.0
    extra: dict = field(default_factory=dict)
    refit: dict = field(default_factory=dict)

    @property
    def passes(self) -> bool:
        """Significant and physically possible."""
        return self.physical and self.p_value < ALPHA and self.score > 0


def _group_elements(setup: Setup) -> list[tuple[str, ...]]:
    """Groups (size >= 2) of elements whose stiffness/damping use the same parameters."""
    groups: dict = {}
    declared = set(setup.superset.elements) if setup.superset else set(setup.model.elements)
    for name, el in setup.model.elements.items():
        if name not in declared:
            continue
        syms = set()
        for ex in (el.stiffness, el.damping):
            if ex is not None:
                syms |= ex.free_symbols
        if syms:
            groups.setdefault(frozenset(syms), []).append(name)
    return [tuple(v) for v in groups.values() if len(v) >= 2]


def _cat(sims: list, key: str, i: int) -> np.ndarray:
    return np.concatenate([s[key][i] for s in sims])


def _used(setup: Setup) -> tuple[set, dict]:
    """(kind, site) pairs switched on by the active effects, and the slots in use per kind."""
    used, slots = set(), {}
    for c in setup.effects:
        used |= {(c.kind, e) for e in (c.sites if c.spec.acts == "element" else c.sites[:1])}
        slots[c.kind] = slots.get(c.kind, 0) + 1
    return used, slots


def _site_stats(setup: Setup, res: FitResult, M: np.ndarray, peak: dict | None) -> dict:
    """:class:`SiteStats` of every site of the superset, by (acts, site)."""
    sim, sup = setup.sim, setup.superset
    out = {}
    el_idx = {n: i for i, n in enumerate(sim.element_names)}
    for en in sup.elements:
        i = el_idx[en]
        d, v, F = (_cat(res.sims, key, i) for key in ("d", "v", "force"))
        out[("element", en)] = SiteStats(en, float(np.sqrt(np.mean(d ** 2))) or 1e-6,
                                         float(np.sqrt(np.mean(v ** 2))) or 1e-6, float(np.std(F)) or 1.0)
    for cn in sup.coords:
        j = sim.coord_names.index(cn)  # M is ordered as the independent coordinates
        Ft = float(np.std(_cat(res.sims, "qdd", j)) * abs(M[j, j])) or 1.0
        out[("coordinate", cn)] = SiteStats(cn, force_std=Ft, peak=peak, mass=float(abs(M[j, j])) or 1.0)
    for ch in sup.outputs:
        if ch in setup.channels:
            out[("output", ch)] = SiteStats(ch, channel_std=float(setup.scales[ch]) or 1.0)
    dt = float(np.median(np.concatenate([np.diff(r.t) for r in setup.records])))
    for name in getattr(sup, "inputs", ()):
        out[("input", name)] = SiteStats(name, dt=dt)
    return out


def _site_candidates(setup: Setup, stats: dict) -> list[tuple[Candidate, float]]:
    """Step 1: every kind's variants at every site where it can act and is not on yet, with amplitude steps."""
    used, slots = _used(setup)
    out = []
    for name, k in KINDS.items():
        slot = slots.get(name, 0) if k.slots > 1 else 0
        if slot >= k.slots:
            continue
        for site in setup.superset.sites(name):
            st = stats.get((k.acts, site))
            if st is None or (k.slots == 1 and (name, site) in used):
                continue
            st.slot = slot
            here = setup.superset.site_aux(site) if k.acts == "element" else {}
            out += [(Candidate(name, (site,), {**aux, **here}, slot=slot), eps) for aux, eps in k.variants(st)]
    return out


def _sensitivities(setup: Setup, res: FitResult, base: list, log) -> tuple[np.ndarray, dict]:
    """Step 2: one batched simulation per record, one column per candidate amplitude.

    Returns the weighted residual and ``{(candidate index, key): d residual / d amplitude}``.
    """
    sim, sup = setup.sim, setup.superset
    amp_cols = [(ci, key, eps) for ci, (c, eps) in enumerate(base) for key in c.spec.amplitude_keys()]
    p0 = setup.full_params(res.params)
    pidx = {n: i for i, n in enumerate(sim.param_names)}
    log(f"scoring {len(base)} site candidates ({len(amp_cols)} sensitivities, one batched simulation per record)")
    cols, r_base = [], []
    for k, trial in enumerate(setup.trials):
        P = np.repeat(p0[:, None], 1 + len(amp_cols), axis=1)
        for b, (ci, key, eps) in enumerate(amp_cols, start=1):
            c = base[ci][0]
            kv = {kk: 0.0 for kk in c.spec.amplitude_keys()}
            kv[key] = eps
            for name, val in sup.expand(c, kv).items():
                P[pidx[name], b] = val
        X = np.repeat(res.x0[k][:, None], P.shape[1], axis=1)
        R = setup.residual(k, sim.simulate_batch(trial, P, X, signals=False), slice(None))
        r_base.append(R[0])
        cols.append((R[1:] - R[0][None, :]) / np.array([e for _, _, e in amp_cols])[:, None])
    S = np.hstack(cols).T  # (n_obs, n_amp)
    return np.concatenate(r_base), {(ci, key): S[:, m] for m, (ci, key, _) in enumerate(amp_cols)}


def _entries(setup: Setup, base: list, by_param: dict, perp, r_p: np.ndarray, mass: dict, peak) -> list:
    """Step 3: the candidates to test: per site, shared over element groups, and the kinds' combinations."""
    def columns(ci: int, c: Candidate) -> np.ndarray:
        return np.stack([by_param[(ci, k)] for k in c.spec.amplitude_keys()], 1)

    entries = [(c, columns(ci, c), c.spec.amplitude_keys(), {}) for ci, (c, _) in enumerate(base)]
    groups = _group_elements(setup)
    for name, k in KINDS.items():
        mine = [(ci, c) for ci, (c, _) in enumerate(base) if c.kind == name]
        if k.acts == "element" and k.shared:
            for grp in groups:
                per_site: dict = {}
                for ci, c in mine:
                    if c.sites[0] in grp:
                        per_site.setdefault(c.sites[0], []).append((ci, c))
                n_var = min((len(per_site.get(e, [])) for e in grp), default=0)
                for gi in range(n_var):  # the same variant (e.g. gap, smoothing) at every member
                    sel = [per_site[e][gi] for e in grp]
                    col = sum(columns(ci, c) for ci, c in sel)
                    cand = Candidate(name, tuple(grp), k.merge_aux([c for _, c in sel]))
                    entries.append((cand, col, k.amplitude_keys(), {}))
        entries += k.combine([(c, columns(ci, c)) for ci, c in mine], perp, r_p, mass, peak)
    return entries


def _score_entry(setup: Setup, entry: tuple, perp, r_p: np.ndarray, rss0: float, n_par: int, family: dict,
                 peak) -> Scored:
    """Step 4: the regression, F test (on the whitened residual, corrected within the kind) and sign check.

    The regression ``r_p + C_p beta`` (least squares) gives the score (the fraction of the
    residual's sum of squares explained) and the refit's start; the test is the same
    regression on the residual and columns whitened by the noise model of the regression's
    own residual (:class:`~.noise.NoiseModel`), on the whitened samples, and its p-value is
    corrected over ``family[kind]`` (the sites its kind is scored at this round) times the
    kind's scan width: never over the other kinds (:func:`family_sizes`).
    """
    c, C, keys, extra = entry
    Cp = perp(C)
    beta, *_ = np.linalg.lstsq(Cp, -r_p, rcond=None)
    e = r_p + Cp @ beta
    rss1 = float(e @ e)
    m = C.shape[1]
    gain = max(rss0 - rss1, 0.0)
    nm = NoiseModel.fit(_sizes(setup), e)
    rw, Cw = nm.whiten(r_p), nm.whiten(Cp)
    bw, *_ = np.linalg.lstsq(Cw, -rw, rcond=None)
    ew = rw + Cw @ bw
    n = nm.n
    fst, p = f_test(float(rw @ rw), float(ew @ ew), m, n, n_par + m)
    p_adj = min(1.0, p * family.get(c.kind, 1) * c.spec.search_width(peak))
    c.init = c.spec.init_values(c, list(beta), peak)
    physical = all(c.init[s.key] > 0 for s in c.spec.params if s.sign == "+" and s.key in c.init)
    ev = c.spec.describe(c, peak)
    ev += (f"; with corrections of the existing parameters it explains {100 * gain / max(rss0, 1e-300):.1f}% of the "
           f"residual (F = {fst:.3g} on {m} and {n - n_par - m} d.o.f. of the whitened residual, AR order up to "
           f"{max(nm.orders, default=0)}; p = {p_adj:.2g} corrected over the {family.get(c.kind, 1)} site(s) of "
           f"{c.kind})")
    if not physical:
        ev += "; rejected: the estimate has a physically impossible sign"
    return Scored(c, gain / max(rss0, 1e-300), p_adj, physical, ev, fst, float(n), extra)


def family_sizes(cands) -> dict:
    """The false-alarm family of each kind: the number of distinct sites it is tested at (``{kind: count}``).

    ``cands`` are candidates (or scored candidates, or entries whose first item is one).  A kind's
    test is corrected over its own sites only, so adding a kind to the library leaves every other
    kind's p-value unchanged (docs/closing_the_loop.md, "false-alarm control").
    """
    sites: dict = {}
    for x in cands:
        c = x.cand if hasattr(x, "cand") else (x[0] if isinstance(x, tuple) else x)
        sites.setdefault(c.kind, set()).add(c.site)
    return {k: len(v) for k, v in sites.items()}


def _sizes(setup: Setup) -> list:
    """``(channels, samples)`` of each record: the stacking of a weighted residual."""
    return [(len(setup.channels), r.t.size) for r in setup.records]


def _best_per_site(out: list[Scored], taken: set) -> list[Scored]:
    """Step 5: one entry per (kind, site), its best variant (the others named in its evidence), ranked and labelled."""
    best: dict = {}
    variants: dict = {}
    for s in out:
        key = (s.cand.kind, s.cand.site)
        variants.setdefault(key, []).append(s)
        if key not in best or (s.passes, s.score) > (best[key].passes, best[key].score):
            best[key] = s
    for key, s in best.items():
        others = [o for o in variants[key] if o is not s]
        if others:
            s.evidence += "; variants also scored: " + ", ".join(
                f"{o.cand.spec.variant_label(o.cand)} (score {o.score:.3g})" for o in others)
    ranked = sorted(best.values(), key=lambda s: (s.passes, s.score), reverse=True)
    for s in ranked:
        stem = "_".join(s.cand.sites) if s.cand.spec.acts == "element" else s.cand.sites[0]
        s.cand.label = unique_label(f"{stem}_{s.cand.spec.short}", set(taken))
    return ranked


def score_candidates(setup: Setup, res: FitResult, taken: set, log=lambda m: None) -> tuple[list[Scored], dict | None]:
    """Score every candidate effect against the residual of fit ``res``.

    The pipeline: the kinds' variants at every site (:func:`_site_candidates`), their output
    sensitivities in one batched simulation (:func:`_sensitivities`), the entries to test
    (per site, shared, combined: :func:`_entries`), the regression and test of each
    (:func:`_score_entry`) and one ranked entry per (kind, site) (:func:`_best_per_site`).

    Parameters
    ----------
    setup, res : Setup, FitResult
        The current model (a superset model with the active effects switched on) and its fit.
    taken : set
        Names already used in the model (for unique labels of the added parameters).

    Returns
    -------
    scored : list of Scored
        Best first.
    peak : dict or None
        The residual's spectral peak used for harmonic candidates.
    """
    M, _, _ = setup.sim.linear_matrices(setup.full_params(res.params))
    peak = residual_peak(setup, res)
    base = _site_candidates(setup, _site_stats(setup, res, M, peak))
    r, by_param = _sensitivities(setup, res, base, log)
    # the existing parameters' and initial states' sensitivities are projected out
    J = res.jac
    keep = np.linalg.norm(J, axis=0) > 0
    Q, _ = np.linalg.qr(J[:, keep]) if keep.any() else (np.zeros((r.size, 0)), None)

    def perp(A):
        return A - Q @ (Q.T @ A)

    r_p = perp(r)
    rss0 = float(r_p @ r_p)
    idx = setup.sim.coord_names.index
    mass = {cn: float(M[idx(cn), idx(cn)]) for cn in setup.superset.coords}
    entries = _entries(setup, base, by_param, perp, r_p, mass, peak)
    family = family_sizes(entries)
    out = [_score_entry(setup, e, perp, r_p, rss0, res.n_params, family, peak) for e in entries]
    return _best_per_site(out, taken), peak


def refit_test(setup: Setup, res0: FitResult, res1: FitResult, n_tests: int) -> tuple[float, float, float, int]:
    """F test of a nonlinear refit ``res1`` (model with the effect) against ``res0`` (without).

    Prediction-error form: both residuals are whitened by the noise model of the refit's
    residual (:class:`~.noise.NoiseModel`, an AR filter per record and channel), and the gain
    in the whitened sum of squares per added parameter is tested against the whitened
    residual per degree of freedom, on the whitened samples.  The p-value is corrected over
    ``n_tests``: the candidate's own family (its kind's sites this round, times its scan
    width), never the whole library.

    Returns
    -------
    fstat, p_adj, n_eff, n_white
        ``n_eff`` is the Bartlett effective sample size of the refit residual
        (:func:`effective_samples`, kept for the lookahead's evidence scale), ``n_white`` the
        whitened samples the test counts.
    """
    m = max(res1.n_params - res0.n_params, 1)
    neff = max(_neff(setup, res1.residual), res1.n_params + 2.0)
    nm = NoiseModel.fit(_sizes(setup), res1.residual)
    w0, w1 = nm.whiten(res0.residual), nm.whiten(res1.residual)
    fst, p = f_test(float(w0 @ w0), float(w1 @ w1), m, nm.n, res1.n_params)
    return fst, min(1.0, p * max(n_tests, 1)), float(neff), int(nm.n)
