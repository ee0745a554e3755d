"""Run the Malik et al. gondola car (examples/freight_18_9996.py) over track: stability and speed sweep.

What this script does (issue 4, items 5 and 7):

* **Track input** (:func:`track_inputs`): the library's generator
  (:func:`lagrange_gen.track.vehicle_inputs`) wired to the model's 16 inputs
  ``eta_z<i><m><j>`` / ``eta_y<i><m><j>`` (bogie i, wheelset m, side j = 1 left, 2 right). The
  wheelset positions behind the leading one are computed from the model's ``l`` and ``l1``
  (0, 2 l1, 2 l, 2 l + 2 l1), each wheel sees its rail's profile delayed by tau = xi / C; the
  deterministic dips of eq. (11) (L_B = 25 m, lambda = 3 m, depth eta_B0) lie on both rails; the
  random vertical and horizontal irregularities come from the paper's spectrum (or FRA / German)
  at a level sigma. The horizontal irregularity is one profile per rail, so every wheel on one
  side sees the same signal (delayed by its xi / C; ``literal_alignment=True`` drops the delay, the
  literal reading of the paper).
* **Linear stability** (:func:`first_order_matrix`, :func:`stability`, :func:`critical_speed`):
  eigenvalues of the first-order system built from ``eom.M``, ``eom.C``, ``eom.K``. The 8 half
  DOF (massless rails, zero rows of M) are kept as first-order states: their rows
  ``C_hf q'_f + C_hh q'_h + K_h q = 0`` are solved for ``q'_h``; the state is ``[q, q'_f]``, the
  same as the compiled module's (its Jacobian at rest agrees, see ``tests/seeds/test_freight_on_track.py``).
  The eigenvalues, modes, sweeps and the critical speed are the library's (``lg.modes``,
  ``lg.critical_speed``, :func:`lagrange_gen.analysis.eigen_sweep`); :data:`LABELS` names the
  coordinates in the mode names.
* **Nonlinear critical speed** (:func:`ramp_down`): the ramp-down method of
  :func:`lagrange_gen.analysis.nonlinear_critical_speed` on the compiled car (smooth track).
* **Time domain** (:func:`run_speed`, :func:`sweep`): compiled runs over 60-150 km/h, RMS and peak
  values of the quantities the paper plots, RMS accelerations, dominant frequencies (Welch).

Commands::

    python examples/freight_run.py stability          # linear critical speed, modes, sensitivities
    python examples/freight_run.py sweep              # time-domain sweep + figures in docs/figures
    python examples/freight_run.py all                # both
    python examples/freight_run.py ramp               # nonlinear critical speed (ramp-down) + figure
    python examples/freight_run.py demo               # build, critical speed, 10 s at 100 km/h (README)
    python examples/freight_run.py demo --friction smooth   # the same on the smoothed friction law

The car runs on true dry friction (``components.DryFriction`` in its wedges and centre plates: stick
and slip located as events; linearised about the stuck state), the model file's default;
``--friction smooth`` (or ``LAGRANGE_GEN_FREIGHT_FRICTION=smooth``) takes the earlier smoothed
law ``F tanh(v / v_f)`` (examples/freight_18_9996_smooth.py).

The speed is the model parameter ``V`` (m/s); every function here takes km/h and passes
``V = speed / 3.6`` in ``params``.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

import lagrange_gen as lg
from lagrange_gen import track
from lagrange_gen.common.choices import INTEGRATORS, cli_choices, cli_help
from lagrange_gen.analysis import friction_params
from lagrange_gen.runtime.prepare import prepare

HERE = Path(__file__).resolve().parent
MODEL_FILE = HERE / "freight_18_9996.py"
SMOOTH_FILE = HERE / "freight_18_9996_smooth.py"   #: the same car on the smoothed friction law
FRICTIONS = ("true", "smooth")                     #: the car's dry-friction laws (true: the default)
FRICTION_ENV = "LAGRANGE_GEN_FREIGHT_FRICTION"     #: read by the model file when it is loaded
FIG_DIR = HERE.parent / "docs" / "figures"

IM = ((1, 1), (1, 2), (2, 1), (2, 2))        #: wheelsets in the model's order (bogie, wheelset)
SIDES = (("left", 1), ("right", 2))          #: generator side name, model side index j
PAPER_SPEEDS = (60.0, 80.0, 100.0, 120.0, 140.0, 150.0)
#: Table 3 of the paper: {process: {speed km/h: (simulation Hz, experiment Hz)}}
TABLE3 = {
    "Delta_cz11": {100: ((1.02,), (1.02,)), 120: ((1.02, 1.12), (1.22,)),
                   140: ((1.02, 1.22), (0.73, 1.41)), 150: ((0.83, 1.02, 1.61), (0.78, 1.6))},
    "Delta_theta1": {100: ((0.98,), (0.97,)), 120: ((0.97, 1.17), (1.2,)),
                     140: ((0.78, 1.07, 1.51), (0.85, 1.56)), 150: ((0.73, 0.97, 1.51), (0.78, 1.51))},
    "Delta_psi1": {100: ((0.87,), (0.97,)), 120: ((1.22,), (1.22,)),
                   140: ((1.41,), (1.41,)), 150: ((1.51,), (1.51,))},
}
#: outputs reported per speed (name, unit factor, unit label)
REPORTED = (("S_cz11", 1e-3, "kN"), ("S_cy11", 1e-3, "kN"), ("Delta_cz11", 1e3, "mm"),
            ("Delta_theta1", 1e3, "mrad"), ("Delta_psi1", 1e3, "mrad"), ("theta_K", 1e3, "mrad"),
            ("psi_K", 1e3, "mrad"))
#: the outputs whose RMS the demo checks against a tight-tolerance run (as benchmarks/bench_freight_friction.py)
KEY_OUTPUTS = ("S_cz11", "S_cy11", "Delta_cz11", "Delta_psi1", "acc_z_body", "acc_y_body", "acc_y_axle11")
ACCELERATIONS = ("acc_z_body", "acc_y_body", "acc_z_body_1", "acc_y_body_1", "acc_z_frame11",
                 "acc_y_bogie1", "acc_z_box111", "acc_y_axle11")


# ----------------------------------------------------------------------------- model access
@lru_cache(maxsize=4)
def load_eom(friction: str | None = None) -> Any:
    """Load and derive the freight car once per process (and friction law).

    Parameters
    ----------
    friction : {"true", "smooth"} or None
        The wedges' and centre plates' dry friction: ``"true"`` (``components.DryFriction``, stick
        and slip as located events), ``"smooth"`` (``F tanh(v / v_f)``, examples/freight_18_9996_smooth.py),
        or None: the model file's own choice (``LAGRANGE_GEN_FREIGHT_FRICTION``, default true).

    Returns
    -------
    lagrange_gen.derivation.eom.EOM
        The reduced equations (22 DOF + 8 half DOF).
    """
    if friction is None:
        return lg.derive(lg.load_model(str(MODEL_FILE)))
    if friction not in FRICTIONS:
        raise ValueError(f"friction must be one of {', '.join(FRICTIONS)} (or None: the model file's default), "
                         f"got {friction!r}")
    if friction == "smooth":
        return lg.derive(lg.load_model(str(SMOOTH_FILE)))
    old = os.environ.get(FRICTION_ENV)
    os.environ[FRICTION_ENV] = "true"
    try:
        return lg.derive(lg.load_model(str(MODEL_FILE)))
    finally:
        if old is None:
            os.environ.pop(FRICTION_ENV, None)
        else:
            os.environ[FRICTION_ENV] = old


def get_system(eom: Any | None = None) -> Any:
    """Build (or fetch from the content-hash cache) the compiled module of the freight car."""
    return lg.build(eom if eom is not None else load_eom())


def param_values(eom: Any, params: Mapping[str, float] | None = None) -> dict[str, float]:
    """Default parameter values (SI) by name, overridden by ``params``."""
    vals = {p.name: float(v) for p, v in eom.defaults.items()}
    for k, v in (params or {}).items():
        if k not in vals:
            raise KeyError(f"unknown parameter {k!r} of the freight car")
        vals[k] = float(v)
    return vals


def speed_params(speed_kmh: float, params: Mapping[str, float] | None = None) -> dict[str, float]:
    """``params`` with the model's speed parameter ``V`` (m/s) set from ``speed_kmh``."""
    out = dict(params or {})
    out["V"] = float(speed_kmh) / 3.6
    return out


# ----------------------------------------------------------------------------- track input
def wheel_positions(eom: Any, params: Mapping[str, float] | None = None) -> list[float]:
    """Distances xi (m) of the wheelsets behind the leading one, in the model's order.

    Bogie 1 is at x = +l and wheelset 1 of a bogie at +l1 (docs/studies/freight_18_9996.md, section 1),
    so the order (1,1), (1,2), (2,1), (2,2) lies at 0, 2 l1, 2 l, 2 l + 2 l1.
    """
    pv = param_values(eom, params)
    l, l1 = pv["l"], pv["l1"]
    return [0.0, 2 * l1, 2 * l, 2 * l + 2 * l1]


def input_names() -> dict[tuple[int, str, str], str]:
    """Map the generator's (wheel index, side, direction) to the model's input names."""
    names = {}
    for w, (i, m) in enumerate(IM):
        for side, j in SIDES:
            names[(w, side, "vertical")] = f"eta_z{i}{m}{j}"
            names[(w, side, "alignment")] = f"eta_y{i}{m}{j}"
    return names


def _spectra(spectrum: str) -> tuple[Any, Any]:
    """Vertical and alignment spectra for 'paper', 'fra1'..'fra6', 'german-low'/'-high', 'none'."""
    key = spectrum.lower()
    if key == "none":
        return None, None
    if key == "paper":
        return "paper", "paper"
    return f"{key}:vertical", f"{key}:alignment"


def track_inputs(t: np.ndarray, speed_kmh: float, *, depth: float = 10e-3, sigma: float | None = 1e-3,
                 spectrum: str = "paper", literal_alignment: bool = False, seed: int | None = 1,
                 eom: Any | None = None, params: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """The 16 irregularity inputs of the freight car sampled on ``t``.

    Parameters
    ----------
    t : ndarray
        Output times (s), strictly increasing.
    speed_kmh : float
        Running speed C (km/h).
    depth : float
        Depth eta_B0 (m) of the eq. (11) joint dips (L_B = 25 m, lambda = 3 m), both rails; 0: none.
    sigma : float or None
        Standard deviation (m) of the random vertical and horizontal irregularities (the paper's
        delta_eta, 0.5-2 mm). ``None`` keeps the spectrum's own level (FRA / German).
    spectrum : str
        'paper' (the paper's filtered white noise), 'fra1'..'fra6', 'german-low', 'german-high',
        or 'none' (dips only).
    literal_alignment : bool
        True: the horizontal irregularity is the identical signal under all wheels of one side
        (no delay); False (default): the same rail profile, delayed by xi / C at each wheel.
    seed : int or None
        Random seed (one independent stream per rail and direction).
    eom, params
        For the wheel positions (parameters ``l``, ``l1``).

    Returns
    -------
    dict
        ``{input name: samples on t}`` for all 16 inputs (m).
    """
    eom = eom if eom is not None else load_eom()
    vpsd, apsd = _spectra(spectrum)
    sig = sigma if vpsd is not None else None
    return track.vehicle_inputs(
        t, float(speed_kmh) / 3.6, wheel_positions(eom, params), input_names(),
        depth=depth, rail_length=25.0, wavelength=3.0,
        vertical_psd=vpsd, alignment_psd=apsd, sigma_vertical=sig, sigma_alignment=sig,
        vertical_mode="independent", alignment_mode="independent",
        delay_alignment=not literal_alignment, seed=seed)


# ----------------------------------------------------------------------------- linear stability
def linear_matrices(eom: Any, params: Mapping[str, float] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric M, C, K of the linearisation about rest (inputs zero) at ``params``."""
    from lagrange_gen.runtime.linear import linear_matrices as _linear_matrices

    pv = param_values(eom, params)
    return _linear_matrices(eom, {p.name: pv[p.name] for p in eom.params})


def first_order_matrix(eom: Any, params: Mapping[str, float] | None = None) -> np.ndarray:
    """State matrix A of x' = A x, x = [q (all n), q'_f (coordinates with inertia)].

    :func:`lagrange_gen.runtime.linear.first_order_matrix` of :func:`linear_matrices` (the half-DOF rows
    solved for their rates and substituted into the rows with inertia).
    """
    from lagrange_gen.runtime.linear import first_order_matrix as _first_order_matrix

    M, C, K = linear_matrices(eom, params)
    return _first_order_matrix(M, C, K, [eom.index(c) for c in eom.half_dof])


#: readable names of the freight car's coordinates (docs/studies/freight_18_9996.md, section 1)
LABELS = {"q1": "body bounce", "q2": "body pitch", "q3": "body roll", "q4": "body lateral", "q5": "body yaw",
          "q6": "bolster 1 roll", "q7": "bolster 2 roll", "q8": "bogie 1 yaw", "q9": "bogie 2 yaw",
          "q10": "side frame 1 yaw", "q11": "side frame 2 yaw", "q12": "side frame 1 lateral",
          "q13": "side frame 2 lateral", "q30": "longitudinal",
          **{f"q{14 + k}": f"wheelset {im[0]}{im[1]} bounce" for k, im in enumerate(IM)},
          **{f"q{18 + k}": f"wheelset {im[0]}{im[1]} roll" for k, im in enumerate(IM)},
          **{f"q{22 + k}": f"rail {i}{m}{j} lateral" for k, (i, m, j) in
             enumerate((i, m, j) for i, m in IM for j in (1, 2))}}

_POINTS: dict[tuple[int, str], Any] = {}


def true_friction(eom: Any) -> bool:
    """Whether ``eom`` is the car on true dry friction (``components.DryFriction`` contacts: the default)."""
    return bool(getattr(eom, "contacts", ()))


def linear_point(eom: Any, friction: str = "stuck") -> Any:
    """The library's :class:`lagrange_gen.analysis.LinearPoint` of ``eom`` (M, C, K lambdified once).

    ``friction`` (``"stuck"`` or ``"sliding"``) is the state of the true-friction car's DryFriction
    contacts the linearisation is taken about (:func:`lagrange_gen.linearize`); the smoothed car has
    none, its friction being the viscous slope ``F / v_f`` of ``F tanh(v / v_f)``.
    """
    from lagrange_gen.analysis import LinearPoint

    hit = _POINTS.get((id(eom), friction))
    if hit is None or hit.eom is not eom:
        hit = _POINTS[(id(eom), friction)] = LinearPoint(eom, friction=friction)
    return hit


def modes(eom: Any, speed_kmh: float, params: Mapping[str, float] | None = None,
          friction: str = "stuck") -> list[Any]:
    """``lg.modes`` at ``speed_kmh``: :class:`~lagrange_gen.analysis.Mode` list, by natural frequency."""
    return linear_point_at(eom, params, friction).modes({"V": speed_kmh / 3.6}, labels=LABELS)


def leading(eom: Any, speed_kmh: float, params: Mapping[str, float] | None = None,
            friction: str = "stuck") -> tuple[float, float]:
    """Real part (1/s) and frequency (Hz) of the least damped oscillatory mode."""
    osc = [m for m in modes(eom, speed_kmh, params, friction) if m.kind == "oscillatory"]
    m = max(osc, key=lambda mm: mm.eigenvalue.real)
    return float(m.eigenvalue.real), float(m.frequency)


def linear_point_at(eom: Any, params: Mapping[str, float] | None = None, friction: str = "stuck") -> Any:
    """:func:`linear_point` with the base parameters ``params`` (validated by name)."""
    return linear_point(eom, friction).with_params(params)


def critical(eom: Any, params: Mapping[str, float] | None = None, lo: float = 20.0,
             hi: float = 250.0, friction: str = "stuck") -> Any:
    """``lg.critical_speed`` over ``[lo, hi]`` km/h (None if stable throughout).

    The true-friction car is linearised about its stuck state (``friction="stuck"``: every contact
    that can stick held stuck) or with all contacts sliding (``"sliding"``).
    """
    from lagrange_gen.analysis import critical_speed as _cs

    return _cs(linear_point_at(eom, params, friction), "V", (lo / 3.6, hi / 3.6), labels=LABELS, n_grid=47)


def critical_speed(eom: Any, params: Mapping[str, float] | None = None, lo: float = 20.0,
                   hi: float = 250.0, friction: str = "stuck") -> tuple[float, float]:
    """Lowest speed (km/h) at which a mode becomes unstable, and its frequency (Hz).

    :func:`lagrange_gen.critical_speed` (grid bracket, Brent refinement) about the stuck state of the
    true-friction car (``friction``, :func:`critical`). Returns ``(inf, nan)`` if the system is stable
    up to ``hi``.
    """
    cs = critical(eom, params, lo, hi, friction)
    return (float("inf"), float("nan")) if cs is None else (cs.speed * 3.6, cs.frequency)


def energy_shares(eom: Any, speed_kmh: float, params: Mapping[str, float] | None = None,
                  which: int = 0, friction: str = "stuck") -> dict[str, float]:
    """Kinetic-energy shares of the coordinates in the ``which``-th least damped oscillatory mode."""
    osc = sorted((m for m in modes(eom, speed_kmh, params, friction) if m.kind == "oscillatory"),
                 key=lambda mm: -mm.eigenvalue.real)
    return dict(osc[which].energy)


GROUPS = {"body lateral/roll/yaw (q3-q5)": ("q3", "q4", "q5"),
          "body bounce/pitch (q1, q2)": ("q1", "q2"),
          "bolsters roll/yaw (q6-q9)": ("q6", "q7", "q8", "q9"),
          "side frames yaw/lateral (q10-q13)": ("q10", "q11", "q12", "q13"),
          "wheelsets bounce/roll (q14-q21)": tuple(f"q{n}" for n in range(14, 22)),
          "longitudinal (q30)": ("q30",)}


def grouped_shares(shares: Mapping[str, float]) -> dict[str, float]:
    """Sum :func:`energy_shares` over the body groups of :data:`GROUPS`."""
    return {g: sum(shares.get(c, 0.0) for c in cs) for g, cs in GROUPS.items()}


#: linearisation variants of the smoothed friction laws F tanh(v / v_f) (stuck slope F / v_f): the
#: describing function of Coulomb friction at velocity amplitude U (v_f -> pi U / 4,
#: :func:`lagrange_gen.analysis.friction_params`), and sliding (examples/freight_18_9996_smooth.py)
FRICTION_VARIANTS = {
    "stuck (model default, v_f = 0.01 m/s)": {},
    "equivalent at 0.05 m/s amplitude": friction_params(("v_f", "w_f"), 0.05, "coulomb", {"v_f": 0.01, "w_f": 0.01}),
    "equivalent at 0.2 m/s amplitude": friction_params(("v_f", "w_f"), 0.2, "coulomb", {"v_f": 0.01, "w_f": 0.01}),
    "sliding (no friction damping)": {"v_f": 1e9, "w_f": 1e9},
}
#: the same for the true-friction car (the default): (friction state of lg.linearize, parameters)
TRUE_FRICTION_VARIANTS = {
    "stuck (model default: contacts held stuck)": ("stuck", {}),
    "sliding (no friction damping)": ("sliding", {}),
}


def friction_variants(eom: Any) -> dict[str, tuple[str, dict[str, float]]]:
    """The linearisations of :func:`stability_report` for ``eom``: ``{name: (friction, params)}``, the
    model's own first (true friction: stuck and sliding; smoothed: :data:`FRICTION_VARIANTS`)."""
    if true_friction(eom):
        return dict(TRUE_FRICTION_VARIANTS)
    return {k: ("stuck", v) for k, v in FRICTION_VARIANTS.items()}
#: one-at-a-time parameter changes for the sensitivity table
SENSITIVITY = {
    "gamma": (0.05, 0.2), "F_0": (5e6, 2e7), "K_bpsi": (1e6, 1.6e7), "K_wpsi": (2.5e5, 4e6),
    "K_cpsi": (0.0, 2e6), "F_cpsi": (0.0, 4e4), "phi_y": (0.05, 0.2), "K_cy": (1e6, 4e6),
    "D_1y": (1e7, 4e7), "K_0": (0.0, 2e6),
}


def stability(eom: Any, speeds: Sequence[float] = tuple(np.arange(40.0, 161.0, 5.0)),
              params: Mapping[str, float] | None = None, n_modes: int = 4) -> dict[str, np.ndarray]:
    """Real parts and frequencies of the ``n_modes`` least damped oscillatory modes over speed.

    :func:`lagrange_gen.analysis.eigen_sweep` over ``V``; ``sweep`` holds the library's result.
    """
    from lagrange_gen.analysis import eigen_sweep

    lp = linear_point_at(eom, params)
    sw = eigen_sweep(lp, "V", np.asarray(speeds, float) / 3.6, labels=LABELS)
    re = np.full((len(speeds), n_modes), np.nan)
    fq = np.full((len(speeds), n_modes), np.nan)
    for a, ms in enumerate(sw.modes):
        osc = sorted((m for m in ms if m.kind == "oscillatory"), key=lambda mm: -mm.eigenvalue.real)[:n_modes]
        re[a, :len(osc)] = [m.eigenvalue.real for m in osc]
        fq[a, :len(osc)] = [m.frequency for m in osc]
    return {"speed": np.asarray(speeds, float), "real": re, "freq": fq, "sweep": sw}


def stability_report(eom: Any, base: Mapping[str, float] | None = None) -> dict[str, Any]:
    """Critical speeds for the friction variants and the one-at-a-time sensitivities.

    ``base`` overrides model parameters for all of them (e.g. ``{"gamma": 0.05}``).
    """
    base = dict(base or {})
    out: dict[str, Any] = {"variants": {}, "sensitivity": {}}
    for name, (fric, pv) in friction_variants(eom).items():
        vc, fc = critical_speed(eom, {**base, **pv}, friction=fric)
        out["variants"][name] = (vc, fc)
    for p, vals in SENSITIVITY.items():
        out["sensitivity"][p] = {v: critical_speed(eom, {**base, p: v}) for v in vals}
    vc, _ = next(iter(out["variants"].values()))
    s_at = min(vc + 1.0, 250.0) if np.isfinite(vc) else 100.0
    out["shares"] = grouped_shares(energy_shares(eom, s_at, base))
    out["shares_speed"] = s_at
    return out


def ramp_down(system: Any, start_kmh: float = 130.0, stop_kmh: float = 40.0, step_kmh: float = 2.0,
              segment: float = 3.0, settle: float = 15.0, coordinate: str = "q4", kick: float = 5e-3,
              params: Mapping[str, float] | None = None, **kw: Any) -> Any:
    """Nonlinear critical speed by ramp-down (:func:`lagrange_gen.analysis.nonlinear_critical_speed`).

    Starts at ``start_kmh`` with the body displaced laterally by ``kick`` (m), lets the limit
    cycle settle, then lowers the speed by ``step_kmh`` every ``segment`` s on smooth track
    (inputs zero) until the cycle dies. Speeds in the result are m/s.
    """
    from lagrange_gen.analysis import nonlinear_critical_speed

    return nonlinear_critical_speed(system, "V", start_kmh / 3.6, stop_kmh / 3.6, coordinate=coordinate,
                                    params=params, perturbation={coordinate: kick}, settle=settle,
                                    segment=segment, step=step_kmh / 3.6, **kw)


# ----------------------------------------------------------------------------- time domain
def dominant_frequencies(x: np.ndarray, dt: float, fmin: float = 0.3, fmax: float = 5.0,
                         rel: float = 0.3, nmax: int = 3) -> list[float]:
    """Frequencies (Hz) of the largest PSD peaks of ``x`` in [fmin, fmax], strongest first.

    Welch estimate with 20 s segments (0.05 Hz resolution); peaks below ``rel`` times the
    highest are dropped.
    """
    from scipy.signal import find_peaks, welch

    nper = min(x.size, int(round(20.0 / dt)))
    f, p = welch(x - x.mean(), fs=1.0 / dt, nperseg=nper, detrend="linear")
    band = (f >= fmin) & (f <= fmax)
    fb, pb = f[band], p[band]
    if pb.size < 3 or pb.max() <= 0:
        return []
    idx, _ = find_peaks(pb, height=rel * pb.max())
    if idx.size == 0:
        idx = np.array([int(np.argmax(pb))])
    idx = idx[np.argsort(-pb[idx])][:nmax]
    return [float(fb[i]) for i in idx]


def run_speed(system: Any, speed_kmh: float, *, duration: float = 60.0, settle: float = 5.0,
              dt: float = 5e-3, depth: float = 10e-3, sigma: float | None = 1e-3,
              spectrum: str = "paper", seed: int | None = 1, params: Mapping[str, float] | None = None,
              method: str = "dopri5", rtol: float = 1e-5, atol: float = 1e-7,
              literal_alignment: bool = False) -> dict[str, Any]:
    """Simulate the car at one speed over track input and reduce the response.

    Returns
    -------
    dict
        ``speed``, ``wall`` and ``cpu`` (s: wall-clock and process CPU time of the run), ``stats``, ``rms`` and ``peak`` (about the mean, after
        ``settle``) of every output, ``freq`` (dominant frequencies of Delta_cz11, Delta_theta1,
        Delta_psi1), and ``result`` (the :class:`lagrange_gen.runtime.simulate.Result`).
    """
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    inputs = track_inputs(t, speed_kmh, depth=depth, sigma=sigma, spectrum=spectrum, seed=seed,
                          eom=system.eom, params=params, literal_alignment=literal_alignment)
    t0, c0 = time.perf_counter(), time.process_time()
    res = lg.simulate(system, t, inputs=inputs, params=speed_params(speed_kmh, params),
                      method=method, rtol=rtol, atol=atol)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    keep = t >= settle
    rms, peak = {}, {}
    for name, y in res.outputs.items():
        yk = y[keep] - y[keep].mean()
        rms[name] = float(np.sqrt(np.mean(yk**2)))
        peak[name] = float(np.abs(yk).max())
    freq = {k: dominant_frequencies(res.outputs[k][keep], dt) for k in TABLE3}
    return {"speed": float(speed_kmh), "wall": wall, "cpu": cpu, "simulated": float(duration),
            "stats": dict(res.stats), "rms": rms, "peak": peak, "freq": freq, "result": res}


def sweep(system: Any, speeds: Sequence[float] = PAPER_SPEEDS, seeds: Sequence[int] = (1, 2, 3),
          **kw: Any) -> list[dict[str, Any]]:
    """:func:`run_speed` at each speed and seed; RMS and peaks averaged over the seeds.

    The paper averages five runs per case ("mathematical expectation"); the dominant frequency
    lists are taken from the first seed, with the per-seed lists kept in ``freq_all``.
    """
    rows = []
    for s in speeds:
        runs = [run_speed(system, s, seed=sd, **kw) for sd in seeds]
        row = {"speed": float(s), "wall": [r["wall"] for r in runs], "simulated": runs[0]["simulated"],
               "stats": runs[0]["stats"],
               "rms": {k: float(np.mean([r["rms"][k] for r in runs])) for k in runs[0]["rms"]},
               "peak": {k: float(np.mean([r["peak"][k] for r in runs])) for k in runs[0]["peak"]},
               "freq": runs[0]["freq"], "freq_all": [r["freq"] for r in runs],
               "example": runs[0]["result"]}
        rows.append(row)
        print(f"  {s:5.0f} km/h: {len(seeds)} x {row['simulated']:.0f} s simulated in "
              f"{', '.join(f'{w:.2f}' for w in row['wall'])} s wall", flush=True)
    return rows


# ----------------------------------------------------------------------------- figures, tables
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_stability(data: Mapping[str, np.ndarray], path: Path, vcrit: float) -> None:
    """Root-locus style plot: real part and frequency of the least damped modes against speed."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for k in range(data["real"].shape[1]):
        a1.plot(data["speed"], data["real"][:, k], "o-", ms=3, label=f"rank {k + 1} by Re")
        a2.plot(data["speed"], data["freq"][:, k], "o-", ms=3)
    a1.axhline(0.0, color="k", lw=0.8)
    if np.isfinite(vcrit):
        for a in (a1, a2):
            a.axvline(vcrit, color="r", ls="--", lw=0.8)
        a1.text(vcrit + 1, a1.get_ylim()[0] * 0.8, f"{vcrit:.0f} km/h", color="r")
    a1.set_ylabel("Re(lambda) (1/s)")
    a2.set_ylabel("frequency (Hz)")
    a2.set_xlabel("speed (km/h)")
    a1.legend(fontsize=8)
    a1.set_title("Freight car, linearisation about rest: least damped modes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweep(rows: Sequence[Mapping[str, Any]], path_q: Path, path_acc: Path, path_f: Path) -> None:
    """Figures of the speed sweep: plotted quantities, RMS accelerations, frequencies vs Table 3."""
    plt = _plt()
    sp_ = [r["speed"] for r in rows]
    fig, axs = plt.subplots(2, 4, figsize=(13, 6))
    for ax, (name, fac, unit) in zip(axs.flat, REPORTED):
        ax.plot(sp_, [r["peak"][name] * fac for r in rows], "o-", label="peak")
        ax.plot(sp_, [r["rms"][name] * fac for r in rows], "s--", label="RMS")
        ax.set_title(name)
        ax.set_ylabel(unit)
        ax.set_xlabel("km/h")
    axs.flat[-1].axis("off")
    axs.flat[0].legend(fontsize=8)
    fig.suptitle("Dynamic response about the mean against speed (dips 10 mm + random 1 mm)")
    fig.tight_layout()
    fig.savefig(path_q, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in ACCELERATIONS:
        ax.semilogy(sp_, [r["rms"][name] for r in rows], "o-", label=name)
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("RMS acceleration (m/s^2)")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("RMS accelerations: body, bogie (side frame), axle box")
    fig.tight_layout()
    fig.savefig(path_acc, dpi=110)
    plt.close(fig)

    fig, axs = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, name in zip(axs, TABLE3):
        for r in rows:
            fl = r["freq"][name]
            ax.plot([r["speed"]] * len(fl), fl, "bo", ms=6 if fl else 0)
            for fa in r["freq_all"][1:]:
                ax.plot([r["speed"] + 1.5] * len(fa[name]), fa[name], "b.", ms=3)
        for s, (sim, exp) in TABLE3[name].items():
            ax.plot([s - 1.5] * len(sim), sim, "gs", mfc="none")
            ax.plot([s - 3.0] * len(exp), exp, "r^")
        ax.set_title(name)
        ax.set_xlabel("km/h")
    axs[0].set_ylabel("dominant frequency (Hz)")
    axs[0].plot([], [], "bo", label="this model (seed 1; dots: seeds 2, 3)")
    axs[0].plot([], [], "gs", mfc="none", label="paper, simulation")
    axs[0].plot([], [], "r^", label="paper, experiment")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path_f, dpi=110)
    plt.close(fig)


def plot_time(row: Mapping[str, Any], path: Path) -> None:
    """Time histories of Delta_psi1, Delta_theta1 and Delta_cz11 of one run."""
    plt = _plt()
    res = row["example"]
    fig, axs = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for ax, (name, fac, unit) in zip(axs, (("Delta_psi1", 1e3, "mrad"), ("Delta_theta1", 1e3, "mrad"),
                                           ("Delta_cz11", 1e3, "mm"))):
        ax.plot(res.t, res.outputs[name] * fac, lw=0.7)
        ax.set_ylabel(f"{name} ({unit})")
    axs[-1].set_xlabel("t (s)")
    axs[0].set_title(f"{row['speed']:.0f} km/h, seed 1")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep_tables(rows: Sequence[Mapping[str, Any]]) -> str:
    """Markdown tables of the sweep (peaks, RMS, accelerations, frequencies, run times)."""
    lines = ["| km/h | " + " | ".join(f"{n} peak / RMS ({u})" for n, _, u in REPORTED) + " |",
             "|---" * (len(REPORTED) + 1) + "|"]
    for r in rows:
        lines.append(f"| {r['speed']:.0f} | " + " | ".join(
            f"{r['peak'][n] * f:.3g} / {r['rms'][n] * f:.3g}" for n, f, _ in REPORTED) + " |")
    lines += ["", "| km/h | " + " | ".join(ACCELERATIONS) + " |", "|---" * (len(ACCELERATIONS) + 1) + "|"]
    for r in rows:
        lines.append(f"| {r['speed']:.0f} | " + " | ".join(f"{r['rms'][n]:.3g}" for n in ACCELERATIONS) + " |")
    lines += ["", "| km/h | " + " | ".join(f"{n}: model (seeds 1/2/3) | paper sim / exp" for n in TABLE3) + " |",
              "|---" * (2 * len(TABLE3) + 1) + "|"]
    fmt = lambda fl: ", ".join(f"{f:.2f}" for f in fl) or "-"  # noqa: E731
    for r in rows:
        cells = []
        for n in TABLE3:
            cells.append(" / ".join(fmt(fa[n]) for fa in r["freq_all"]))
            ref = TABLE3[n].get(int(r["speed"]))
            cells.append(f"{fmt(ref[0])} / {fmt(ref[1])}" if ref else "-")
        lines.append(f"| {r['speed']:.0f} | " + " | ".join(cells) + " |")
    lines += ["", "| km/h | simulated (s) | wall per run (s) | real-time factor | steps (seed 1) |",
              "|---|---|---|---|---|"]
    for r in rows:
        w = float(np.mean(r["wall"]))
        lines.append(f"| {r['speed']:.0f} | {r['simulated']:.0f} | {w:.2f} | {r['simulated'] / w:.0f} | "
                     f"{r['stats'].get('nsteps')} |")
    return "\n".join(lines)


def stability_tables(rep: Mapping[str, Any]) -> str:
    """Markdown tables of :func:`stability_report`."""
    lines = ["| linearisation of the friction | critical speed (km/h) | frequency (Hz) |", "|---|---|---|"]
    for name, (v, f) in rep["variants"].items():
        lines.append(f"| {name} | {v:.1f} | {f:.2f} |")
    lines += ["", "| parameter (default) | value | critical speed (km/h) | frequency (Hz) |", "|---|---|---|---|"]
    for p, d in rep["sensitivity"].items():
        for v, (vc, fc) in d.items():
            lines.append(f"| {p} | {v:g} | {vc:.1f} | {fc:.2f} |")
    lines += ["", f"Kinetic-energy shares of the least damped mode at {rep['shares_speed']:.0f} km/h:", "",
              "| group | share |", "|---|---|"]
    for g, s in rep["shares"].items():
        lines.append(f"| {g} | {s:.3f} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- command line
def demo(eom: Any, over: Mapping[str, float] | None = None, speed_kmh: float = 100.0,
         duration: float = 10.0) -> int:
    """The README's main job: build the car, find its linear critical speed, run it over track.

    Prints the build summary, the friction model, the critical speed and frequency of the
    linearisation (of the true-friction car, the default, about its stuck state: every DryFriction
    contact that can stick held stuck, :func:`lagrange_gen.linearize`), and the RMS response of a
    ``duration`` s run at ``speed_kmh`` over the paper's track (eq. 11 joint dips of 10 mm plus
    random irregularities at sigma = 1 mm; on true friction event-driven: each stick and slip
    located and restarted), with its steps, events and real-time factor, and the key outputs'
    largest relative RMS difference against a run of the same model at rtol 1e-8
    (``key-output error against a tight-tolerance run: X``, issue 26 item 5).
    """
    m = eom.model
    true = true_friction(eom)
    print(f"model {eom.name}: {len(m.q)} declared coordinates, {len(m.constraints)} constraints -> "
          f"{len(eom.full_dof)} DOF + {len(eom.half_dof)} half DOF")
    if true:
        print(f"dry friction: true stick and slip ({len(eom.contacts)} DryFriction contacts: wedges and centre "
              f"plates; examples/freight_18_9996_smooth.py is the smoothed law)")
    else:
        print("dry friction: smoothed, F tanh(v / v_f) (examples/freight_18_9996.py is the true law)")
    t0 = time.perf_counter()
    system = get_system(eom)
    print(system.summary())
    print(f"(build {time.perf_counter() - t0:.1f} s)")
    t0 = time.perf_counter()
    vc, fc = critical_speed(eom, over)
    about = "about the stuck state (every friction contact held stuck)" if true else \
        "of the smoothed friction (viscous slope F / v_f)"
    print(f"linear critical speed {about}: {vc:.1f} km/h at {fc:.2f} Hz ({time.perf_counter() - t0:.1f} s)")
    # the per-model setup a first run would otherwise do inside its timed call (sympy: parameter rules,
    # constraint domains, the friction contacts' rate rows), done once here; and the symbolic heap loaded
    # so far frozen out of the cycle collector (a full collection through it costs more than the run)
    warm = prepare(system, freeze_heap=True)
    print(f"(run setup, once per model: {warm:.2f} s)")
    try:
        row = run_speed(system, speed_kmh, duration=duration, settle=1.0, params=over)
    finally:
        gc.unfreeze()  # the heap back to the collector (demo() is also called from other code)
    print(f"\n{duration:g} s at {speed_kmh:g} km/h over joint dips (10 mm) and random track "
          f"(sigma 1 mm), RMS about the mean after 1 s:")
    for name, fac, unit in REPORTED:
        print(f"  {name:<14} {row['rms'][name] * fac:10.3f} {unit}")
    for name in ACCELERATIONS:
        print(f"  {name:<14} {row['rms'][name]:10.3f} m/s^2")
    st = row["stats"]
    kind = f"event-driven, {len(row['result'].events)} stick/slip and contact events" if true else "no events"
    print(f"DOPRI5 at rtol 1e-5: {st.get('nsteps')} steps, {st.get('nfev')} right-hand sides, {kind}")
    print(f"simulated {duration:g} s in {row['wall']:.3f} s wall: {duration / row['wall']:.0f}x faster than real time "
          f"({row['cpu']:.3f} s CPU: {duration / row['cpu']:.0f}x; the wall time is the machine's load's too)")
    tight = run_speed(system, speed_kmh, duration=duration, settle=1.0, params=over, rtol=1e-8, atol=1e-10)
    err = max(abs(row["rms"][k] - tight["rms"][k]) / abs(tight["rms"][k]) for k in KEY_OUTPUTS)
    print(f"key-output error against a tight-tolerance run: {err:.2g} (largest relative RMS difference of "
          f"{', '.join(KEY_OUTPUTS)}; rtol 1e-5 against 1e-8, the same {'event-driven ' if true else ''}model)")
    return 0


def ramp_report(eom: Any, over: Mapping[str, float], figures: Path, dump: dict, json_path: Path | None) -> int:
    """Linear and nonlinear (ramp-down) critical speeds, printed and plotted (freight_ramp.png)."""
    from lagrange_gen.analysis.stability import plot_ramp

    vc, fc = critical_speed(eom, over)
    system = get_system(eom)
    t0 = time.perf_counter()
    ramp = ramp_down(system, params=over)
    wall = time.perf_counter() - t0
    print(f"linear critical speed: {vc:.1f} km/h at {fc:.2f} Hz")
    print("ramp-down from 130 km/h (body lateral kick 5 mm, smooth track), q4 amplitude per segment:")
    for s_, amp in zip(ramp.speeds, ramp.amplitudes):
        print(f"  {s_ * 3.6:6.1f} km/h  {amp * 1e3:8.3f} mm")
    nl = "none (the cycle survived)" if ramp.speed is None else f"{ramp.speed * 3.6:.1f} km/h"
    print(f"nonlinear critical speed (cycle dies): {nl}  ({wall:.1f} s wall)")
    stag = "".join(f"_{k}{v:g}" for k, v in over.items())
    path = figures / f"freight_ramp{stag}.png"
    plot_ramp(ramp, path, linear=vc / 3.6, scale=3.6, unit="km/h")
    print(f"figure: {path}")
    if json_path:
        dump["ramp"] = {"linear_kmh": vc, "linear_hz": fc, **ramp.as_dict()}
        json_path.write_text(json.dumps(dump, indent=1, default=float))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``stability``, ``sweep`` or ``all`` (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("demo", "stability", "sweep", "all", "ramp"), nargs="?", default="all")
    ap.add_argument("--speeds", type=float, nargs="+", default=list(PAPER_SPEEDS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--depth", type=float, default=10e-3, help="joint dip depth eta_B0 (m)")
    ap.add_argument("--sigma", type=float, default=1e-3, help="random level delta_eta (m)")
    ap.add_argument("--spectrum", default="paper", help="paper, fra1..fra6, german-low, german-high, none")
    ap.add_argument("--method", default="dopri5", choices=cli_choices(INTEGRATORS), help=cli_help("integrator", INTEGRATORS))
    ap.add_argument("--figures", type=Path, default=FIG_DIR)
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="override a model parameter (SI), e.g. --param gamma=0.05; repeatable")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers to this JSON file")
    ap.add_argument("--friction", choices=FRICTIONS, default=None,
                    help="the car's dry friction: true stick and slip (the model's default) or the smoothed "
                         "F tanh(v / v_f) (default: the model file's, LAGRANGE_GEN_FREIGHT_FRICTION or true)")
    a = ap.parse_args(argv)
    a.figures.mkdir(parents=True, exist_ok=True)
    over = {k: float(v) for k, v in (item.split("=", 1) for item in a.param)}
    t0 = time.perf_counter()
    eom = load_eom(a.friction)
    print(f"derived {eom!r} in {time.perf_counter() - t0:.2f} s")
    dump: dict[str, Any] = {}
    if a.what == "demo":
        return demo(eom, over)
    if a.what == "ramp":
        return ramp_report(eom, over, a.figures, dump, a.json)
    if a.what in ("stability", "all"):
        t1 = time.perf_counter()
        rep = stability_report(eom, over)
        data = stability(eom, params=over)
        vc = next(iter(rep["variants"].values()))[0]
        stag = "".join(f"_{k}{v:g}" for k, v in over.items())
        plot_stability(data, a.figures / f"freight_stability{stag}.png", vc)
        print(stability_tables(rep))
        print(f"(linear analysis {time.perf_counter() - t1:.1f} s)")
        dump["stability"] = {"variants": rep["variants"], "shares": rep["shares"],
                             "sensitivity": {p: {str(k): v for k, v in d.items()} for p, d in rep["sensitivity"].items()}}
    if a.what in ("sweep", "all"):
        t1 = time.perf_counter()
        system = get_system(eom)
        print(system.summary())
        rows = sweep(system, a.speeds, a.seeds, duration=a.duration, depth=a.depth, sigma=a.sigma,
                     spectrum=a.spectrum, method=a.method, params=over)
        tag = ("" if a.spectrum == "paper" else f"_{a.spectrum}") + "".join(
            f"_{k}{v:g}" for k, v in over.items())
        plot_sweep(rows, a.figures / f"freight_vs_speed{tag}.png", a.figures / f"freight_acc_rms{tag}.png",
                   a.figures / f"freight_frequencies{tag}.png")
        for r in rows:
            if int(r["speed"]) in (100, 140):
                plot_time(r, a.figures / f"freight_time_{int(r['speed'])}{tag}.png")
        print(sweep_tables(rows))
        print(f"(sweep {time.perf_counter() - t1:.1f} s)")
        dump["sweep"] = [{k: v for k, v in r.items() if k != "example"} for r in rows]
    if a.json:
        a.json.write_text(json.dumps(dump, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
