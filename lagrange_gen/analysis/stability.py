"""Stability: eigenvalue sweeps over a parameter, the linear and the nonlinear critical speed.

* :func:`eigen_sweep`: the eigenvalues (root locus) and the modes of the linearisation about the
  static equilibrium at each value of one parameter (``M, C, K`` lambdified once, numpy ``eig``
  per point; no sympy in the loop);
* :func:`critical_speed`: the lowest value of the parameter at which the largest real part of the
  non-rigid eigenvalues, ``g(V) = max Re lambda(V)``, crosses zero: bracketed on a grid, refined
  by Brent's method on ``g``; the result carries the :class:`~lagrange_gen.analysis.modes.Mode`
  that goes unstable;
* :func:`nonlinear_critical_speed`: the ramp-down method of the rail standards on a compiled
  system: a perturbed state is run above the critical speed until a limit cycle settles, then the
  speed is lowered in small piecewise-constant steps (state carried over); the speed at which
  the cycle's amplitude dies is the nonlinear critical speed.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.safe_write import save_figure
from lagrange_gen.analysis.modes import RIGID_TOL, LinearPoint, Mode, modes_of, rigid_threshold

__all__ = ["EigenSweep", "eigen_sweep", "CriticalSpeed", "critical_speed",
           "RampDown", "nonlinear_critical_speed", "plot_sweep", "plot_ramp", "STABILITY_RTOL", "stability_threshold"]


@dataclass
class EigenSweep:
    """Eigenvalues and modes of the linearisation over the values of one parameter.

    Attributes
    ----------
    parameter : str
    values : ndarray (npts,)
    eigenvalues : list of ndarray
        The non-rigid eigenvalues at each value (both members of a pair: the root locus).
    modes : list of list of Mode
        The folded modes at each value (sorted by natural frequency).
    """

    parameter: str
    values: np.ndarray
    eigenvalues: list
    modes: list

    def max_real(self) -> np.ndarray:
        """``max Re lambda`` at each value (``-inf`` where there is no non-rigid eigenvalue)."""
        return np.array([e.real.max() if e.size else -np.inf for e in self.eigenvalues])

    def as_dict(self) -> dict:
        """JSON-ready: per value, the modes' frequencies, damping ratios and names."""
        return {"parameter": self.parameter, "values": self.values.tolist(),
                "modes": [[{"natural_frequency": m.natural_frequency, "frequency": m.frequency,
                            "damping_ratio": m.damping_ratio, "real": m.eigenvalue.real, "name": m.name}
                           for m in ms] for ms in self.modes]}


def _point(eom, params, evaluator=None, q0=None, friction="stuck") -> LinearPoint:
    return eom if isinstance(eom, LinearPoint) else LinearPoint(eom, params, q0=q0, evaluator=evaluator,
                                                                friction=friction)


def eigen_sweep(eom, parameter: str, values: Sequence[float], params: Mapping | None = None,
                labels: Mapping[str, str] | None = None, rigid_tol: float = RIGID_TOL,
                with_modes: bool = True, evaluator=None, friction: str | Mapping[str, str] = "stuck") -> EigenSweep:
    """The eigenvalues (and modes) of the linearisation at each value of ``parameter``.

    Parameters
    ----------
    eom : EOM or LinearPoint
        The equations (a :class:`LinearPoint` reuses its lambdified matrices).
    parameter : str
        Name of the swept model parameter (e.g. the speed ``"V"``, m/s).
    values : sequence of float
        Its values.
    params : dict, optional
        The other parameters (by name).
    with_modes : bool
        Also build the :class:`Mode` objects (shapes, energies); False: eigenvalues only (faster).
    friction : {"stuck", "sliding"} or dict
        DryFriction contacts held stuck (default) or sliding (:func:`lagrange_gen.runtime.linear.linearize`);
        ignored when ``eom`` is a :class:`LinearPoint` (its own choice).

    Raises
    ------
    ModelError
        If the model has no parameter ``parameter``.
    """
    lp = _point(eom, params, evaluator, friction=friction)
    lp.check_parameter(parameter)
    vals = np.asarray(values, dtype=float).reshape(-1)
    eigs, mods = [], []
    for v in vals:
        A, Mff, _ = lp.state_matrix({parameter: float(v)})
        w, vec = (np.linalg.eig(A) if with_modes else (np.linalg.eigvals(A), None))
        keep = np.abs(w) > rigid_threshold(A, rigid_tol)
        eigs.append(w[keep])
        mods.append(modes_of(A, Mff, lp.coordinates, lp.full_index, labels, rigid_tol, eig=(w, vec))
                    if with_modes else [])
    return EigenSweep(parameter, vals, eigs, mods)


#: Real parts up to this fraction of the largest eigenvalue magnitude count as zero: the round-off
#: of ``eig`` is ~ 1e-16 of it (an undamped model gives ``Re lambda = +-3.6e-16``), and a growth rate
#: of 1e-9 of the fastest mode's frequency doubles an amplitude only over ~1e8 of its periods.
STABILITY_RTOL = 1e-9

#: Fewest samples of ``dt`` in a ramp-down segment (and in the settling run).
MIN_SAMPLES = 4


def stability_threshold(w: np.ndarray) -> float:
    """The round-off scale of the real parts of eigenvalues ``w``: ``STABILITY_RTOL * max |lambda|``."""
    return STABILITY_RTOL * float(np.abs(w).max()) if w.size else 0.0


def _growth(lp: LinearPoint, parameter: str, value: float, rigid_tol: float) -> tuple[float, float]:
    """``(max Re lambda, its round-off scale)`` of the non-rigid eigenvalues at ``parameter = value``."""
    A, _, _ = lp.state_matrix({parameter: float(value)})
    w = np.linalg.eigvals(A)
    w = w[np.abs(w) > rigid_threshold(A, rigid_tol)]
    return (float(w.real.max()), stability_threshold(w)) if w.size else (-np.inf, 0.0)


def _excess(lp: LinearPoint, parameter: str, value: float, rigid_tol: float) -> float:
    """``max Re lambda - tol``: > 0 only for a growth beyond round-off (the decisions' function)."""
    g, tol = _growth(lp, parameter, value, rigid_tol)
    return g - tol


@dataclass
class CriticalSpeed:
    """The lowest value of a parameter at which a mode becomes unstable.

    Attributes
    ----------
    speed : float
        The critical value (m/s when the parameter is a speed).
    frequency : float
        Damped frequency (Hz) of the mode at the crossing.
    mode : Mode
        The mode that goes unstable (at the crossing, ``damping_ratio`` ~ 0).
    parameter : str
    bracket : (float, float)
        The grid interval the crossing was found in.
    """

    speed: float
    frequency: float
    mode: Mode
    parameter: str = "V"
    bracket: tuple = field(default=(np.nan, np.nan))

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {"parameter": self.parameter, "speed": self.speed, "frequency": self.frequency,
                "bracket": list(self.bracket), "mode": self.mode.as_dict()}


def critical_speed(eom, parameter: str = "V", bounds: tuple[float, float] = (1.0, 100.0),
                   params: Mapping | None = None, n_grid: int = 41, xtol: float = 1e-6,
                   labels: Mapping[str, str] | None = None, rigid_tol: float = RIGID_TOL,
                   evaluator=None, q0=None, info: dict | None = None,
                   friction: str | Mapping[str, str] = "stuck") -> CriticalSpeed | None:
    """The linear critical speed: the lowest ``parameter`` in ``bounds`` where ``max Re lambda = 0``.

    ``g(V) = max Re lambda(V) - tol(V)`` over the non-rigid eigenvalues of the linearisation about
    the static equilibrium (``tol`` the eigenvalues' round-off scale, :func:`stability_threshold`) is
    sampled on ``n_grid`` equally spaced values; the first interval where it changes sign from
    ``<= 0`` to ``> 0`` is refined by :func:`scipy.optimize.brentq` to
    ``xtol`` (relative to the value).

    Parameters
    ----------
    eom : EOM or LinearPoint
    parameter : str
        The speed parameter's name (m/s).
    bounds : (lo, hi)
        The range searched, ``lo < hi``.
    params : dict, optional
        The other parameters.
    info : dict, optional
        Filled with ``"reason"`` when ``None`` is returned: ``"stable"`` (stable over the whole
        range, ``"g_hi"`` the largest real part at ``hi``) or ``"unstable_at_lo"``.
    friction : {"stuck", "sliding"} or dict
        DryFriction contacts held stuck where they can stick (default: the linearisation about
        the stuck state) or sliding, or per contact (:func:`lagrange_gen.runtime.linear.linearize`);
        ignored when ``eom`` is a :class:`LinearPoint`.

    Returns
    -------
    CriticalSpeed or None
        None if no crossing lies in the range (stable throughout, or already unstable at ``lo``).

    Raises
    ------
    ModelError
        If the model has no parameter ``parameter`` or the range is not ``lo < hi``.
    """
    from scipy.optimize import brentq

    lp = _point(eom, params, evaluator, q0, friction)
    lp.check_parameter(parameter)
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ModelError(f"the range must be two numbers (lo, hi), got {bounds!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ModelError(f"the range of {parameter!r} must be finite with lo < hi, got ({lo}, {hi})")
    info = info if info is not None else {}
    grid = np.linspace(lo, hi, max(int(n_grid), 2))
    g_prev, tol = _growth(lp, parameter, grid[0], rigid_tol)
    if g_prev > tol:
        info.update(reason="unstable_at_lo", g_lo=g_prev, tol=tol)
        return None
    for a, b in zip(grid[:-1], grid[1:]):
        g_b, tol = _growth(lp, parameter, b, rigid_tol)
        if g_b > tol:
            vc = brentq(lambda s: _excess(lp, parameter, s, rigid_tol), a, b,
                        xtol=xtol * max(abs(b), 1.0), rtol=1e-12)
            A, Mff, _ = lp.state_matrix({parameter: float(vc)})
            ms = modes_of(A, Mff, lp.coordinates, lp.full_index, labels, rigid_tol)
            mode = max(ms, key=lambda m: m.eigenvalue.real)
            return CriticalSpeed(float(vc), float(mode.frequency), mode, parameter, (float(a), float(b)))
        g_prev = g_b
    info.update(reason="stable", g_hi=g_prev)
    return None


# ----------------------------------------------------------------------------- nonlinear
@dataclass
class RampDown:
    """Result of :func:`nonlinear_critical_speed`.

    Attributes
    ----------
    speed : float or None
        The speed at which the limit cycle died (``None``: it survived to the lowest speed,
        or there was no cycle at the start).
    speeds, amplitudes : ndarray
        Per segment: the speed and the half peak-to-peak amplitude of the observed coordinate
        over the segment's second half.
    coordinate : str
        The observed coordinate.
    start_amplitude : float
        The amplitude after ``settle`` s at the start speed.
    reason : str
        ``"died"`` (``speed`` is the nonlinear critical speed), ``"survived"`` (the cycle lived down
        to the lowest speed) or ``"no_cycle"`` (the perturbation decayed at the start speed: there
        was no limit cycle to ramp down, ``speed`` is None).
    """

    speed: float | None
    speeds: np.ndarray
    amplitudes: np.ndarray
    coordinate: str
    start_amplitude: float = np.nan
    reason: str = ""

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {"speed": self.speed, "coordinate": self.coordinate, "speeds": self.speeds.tolist(),
                "amplitudes": self.amplitudes.tolist(), "start_amplitude": self.start_amplitude,
                "reason": self.reason}


def nonlinear_critical_speed(system, parameter: str, start: float, stop: float, *, coordinate: str,
                             params: Mapping | None = None, perturbation: Mapping[str, float] | None = None,
                             settle: float = 10.0, segment: float = 2.0, step: float | None = None,
                             dt: float = 0.01, die: float = 0.1, inputs_zero: bool = True,
                             **sim_kwargs) -> RampDown:
    """Ramp-down nonlinear critical speed of a compiled system.

    The run starts at ``start`` (above the linear critical speed) from rest perturbed by
    ``perturbation`` (``{coordinate: value}``) and runs ``settle`` s so that a limit cycle forms.
    The speed is then lowered by ``step`` every ``segment`` s (piecewise constant: one
    :func:`lagrange_gen.simulate` call per segment, the end state the next ``y0``) down to
    ``stop``. The cycle has died when the amplitude (half peak-to-peak over a segment's second
    half) falls below ``die`` times the largest amplitude of the ramp so far; the reported speed
    is that segment's (a slow ramp, small ``step`` and long ``segment``, reports it more exactly:
    near the critical speed the decay is slow).  A start amplitude below ``die`` times the
    perturbation means the perturbation decayed at ``start``: there is no cycle to ramp down, and
    the result says so (``reason = "no_cycle"``, no speed) instead of reporting the first step.

    Parameters
    ----------
    system : System
        From :func:`lagrange_gen.builder.build`; its model has a parameter ``parameter`` (m/s).
    parameter : str
        The speed parameter.
    start, stop : float
        Initial and final speed, ``start > stop``.
    coordinate : str
        The coordinate whose oscillation is watched (e.g. a wheelset's lateral displacement).
    perturbation : dict, optional
        Initial coordinate values (default: ``coordinate`` at 1e-3).
    step : float, optional
        Speed decrement per segment (default ``(start - stop) / 40``).
    sim_kwargs
        Passed on to :func:`lagrange_gen.simulate` (``method``, ``rtol``, ...).

    Raises
    ------
    ModelError
        Unknown parameter or coordinate, or ``start <= stop``.
    """
    from lagrange_gen.runtime.simulate import simulate

    if parameter not in system.params:
        raise ModelError(f"model {system.name!r} has no parameter {parameter!r}; its parameters: "
                         f"{', '.join(system.params)}")
    coords = list(system.coordinates)
    if coordinate not in coords:
        raise ModelError(f"model {system.name!r} has no coordinate {coordinate!r}; its coordinates: "
                         f"{', '.join(coords)}")
    if not start > stop:
        raise ModelError(f"the ramp goes down: start ({start}) must exceed stop ({stop})")
    step = float(step) if step else (start - stop) / 40.0
    for what, val in (("settle", settle), ("segment", segment)):
        if not (np.isfinite(val) and val >= MIN_SAMPLES * dt):
            raise ModelError(f"{what} = {val:g} s is shorter than {MIN_SAMPLES} samples of dt = {dt:g} s: an "
                             f"amplitude needs a few periods; give a longer {what}")
    n = len(coords)
    y0 = np.zeros(2 * n)
    for k, v in (perturbation or {coordinate: 1e-3}).items():
        if k not in coords:
            raise ModelError(f"perturbation: no coordinate {k!r} in {system.name!r}")
        y0[coords.index(k)] = float(v)
    kick = float(np.abs(y0[:n]).max())
    if not (np.isfinite(kick) and kick > 0):
        raise ModelError(f"the perturbation is zero (or not finite): {perturbation!r}; a limit cycle needs a start "
                         f"displacement, e.g. {{{coordinate!r}: 1e-3}}")
    inputs = {nm: (lambda t: 0.0 * np.asarray(t)) for nm in system.inputs} if inputs_zero else None
    j = coords.index(coordinate)

    def run(speed, duration, y):
        t = np.arange(0.0, duration + 0.5 * dt, dt)
        res = simulate(system, t, inputs=inputs, params={**(params or {}), parameter: float(speed)},
                          y0=y, **sim_kwargs)
        half = res.q[j][t >= 0.5 * duration]
        amp = 0.5 * float(half.max() - half.min())
        return amp, np.concatenate([res.q[:, -1], res.qd[:, -1]])

    a0, y = run(start, settle, y0)
    speeds, amps = [float(start)], [a0]
    if not a0 >= die * kick:
        return RampDown(None, np.array(speeds), np.array(amps), coordinate, a0, "no_cycle")
    died = None
    s = float(start)
    while s - step >= stop - 1e-12:
        s -= step
        amp, y = run(s, segment, y)
        speeds.append(s)
        amps.append(amp)
        if amp < die * max(amps):
            died = s
            break
    return RampDown(died, np.array(speeds), np.array(amps), coordinate, a0, "survived" if died is None else "died")


# ----------------------------------------------------------------------------- figures
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_sweep(sw: EigenSweep, path, critical: CriticalSpeed | None = None, fmax: float | None = None,
               title: str = "", unit: str = "") -> None:
    """Frequency and damping ratio of every mode against the swept parameter, plus the root locus."""
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.6))
    xs, fs, zs, re, im, vv = [], [], [], [], [], []
    for v, ms, ev in zip(sw.values, sw.modes, sw.eigenvalues):
        for m in ms:
            if fmax is None or m.natural_frequency <= fmax:
                xs.append(v)
                fs.append(m.frequency if m.kind == "oscillatory" else np.nan)
                zs.append(m.damping_ratio)
        sel = ev[(ev.imag > 0) & ((np.abs(ev) <= 2 * np.pi * fmax) if fmax is not None else True)]
        re.extend(sel.real)
        im.extend(sel.imag / (2 * np.pi))
        vv.extend([v] * sel.size)
    xs, fs, zs = map(np.asarray, (xs, fs, zs))
    sc = axs[0].scatter(xs, fs, c=np.clip(zs, -0.2, 0.5), cmap="coolwarm_r", s=9)
    fig.colorbar(sc, ax=axs[0], label="damping ratio (clipped)")
    axs[0].set_ylabel("damped frequency (Hz)")
    axs[1].scatter(xs, zs, s=7, c="tab:blue")
    axs[1].axhline(0.0, color="k", lw=0.8)
    axs[1].set_ylim(max(-0.3, np.nanmin(zs) - 0.02) if zs.size else -0.3, min(1.02, np.nanmax(zs) + 0.02) if zs.size else 1)
    axs[1].set_ylabel("damping ratio")
    for a in axs[:2]:
        a.set_xlabel(f"{sw.parameter} {unit}".strip())
    lc = axs[2].scatter(re, im, c=vv, s=5, cmap="viridis")
    if re:
        r = np.asarray(re)
        axs[2].set_xlim(max(r.min(), -2.0 * 2 * np.pi * max(im)) * 1.05, max(r.max(), 0.0) + 0.05 * np.ptp(r) + 1e-3)
    fig.colorbar(lc, ax=axs[2], label=sw.parameter)
    axs[2].axvline(0.0, color="k", lw=0.8)
    axs[2].set_xlabel("Re lambda (1/s)")
    axs[2].set_ylabel("Im lambda / 2 pi (Hz)")
    axs[2].set_title("root locus")
    if critical is not None:
        for a in axs[:2]:
            a.axvline(critical.speed, color="r", ls="--", lw=0.8)
        axs[1].text(critical.speed, 0.02, f" {critical.speed:.4g}", color="r")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    try:
        save_figure(fig, path)  # the guard of every output file (lagrange_gen.common.safe_write)
    finally:
        plt.close(fig)


def plot_ramp(ramp: RampDown, path, linear: float | None = None, scale: float = 1.0, unit: str = "m/s") -> None:
    """Cycle amplitude against speed during the ramp-down, with the linear critical speed."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(ramp.speeds * scale, ramp.amplitudes, "o-", ms=3, label=f"{ramp.coordinate} amplitude (ramp down)")
    if ramp.speed is not None:
        ax.axvline(ramp.speed * scale, color="b", ls="--", lw=0.9, label=f"nonlinear: {ramp.speed * scale:.4g} {unit}")
    if linear is not None:
        ax.axvline(linear * scale, color="r", ls="--", lw=0.9, label=f"linear: {linear * scale:.4g} {unit}")
    ax.set_xlabel(f"speed ({unit})")
    ax.set_ylabel("half peak-to-peak amplitude")
    ax.invert_xaxis()
    ax.legend(fontsize=8)
    fig.tight_layout()
    try:
        save_figure(fig, path)  # the guard of every output file (lagrange_gen.common.safe_write)
    finally:
        plt.close(fig)
