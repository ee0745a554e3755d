"""Model families of the detection benchmark (``bench_identify_grid.py``): declared model files, the
truth values of their free parameters, their measured channels, their inputs, and the sites where
each kind of effect is placed.

Four families, each a declared model file that ``fit`` reads as it is:

- ``quarter_car``: ``benchmarks/grid_models/quarter_car.py`` (road input, body and wheel
  accelerations and the suspension deflection);
- ``half_car``: ``examples/dmu_trailer_vertical.py`` (the DMU trailer car body on two bogies,
  6 DOF, four track inputs at 20 m/s, five accelerometers): the vehicle of issue 22's regression;
- ``wheelset``: ``benchmarks/grid_models/wheelset_lateral.py`` (lateral wheelset with linear creep
  on a bogie frame, track alignment input);
- ``drive``: ``benchmarks/grid_models/two_mass_drive.py`` (motor and load on an elastic shaft,
  motor torque input, two speeds and the shaft torque measured).

Inputs are band-limited random signals given as functions of time (a filtered noise on a fine
grid, interpolated by a cubic spline), so that a delayed input ``u(t - tau)`` is the same signal
shifted (the ``input_delay`` truth), and the record holds its samples.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfilt

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

__all__ = ["Family", "FAMILIES", "band_signal"]


def band_signal(rng: np.random.Generator, t0: float, t1: float, f_hi: float, std: float,
                f_lo: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """A random signal band-limited to ``[f_lo, f_hi]`` Hz with standard deviation ``std``, as a function of t.

    White noise on a grid 40x finer than ``f_hi`` through a 4th-order Butterworth band (low-pass when
    ``f_lo = 0``), twice forwards-backwards; a cubic spline between the grid points.
    """
    fs = 40.0 * f_hi
    n = int(np.ceil((t1 - t0) * fs)) + 400
    x = rng.standard_normal(n)
    sos = butter(4, [f_lo, f_hi], btype="band", fs=fs, output="sos") if f_lo > 0 else \
        butter(4, f_hi, fs=fs, output="sos")
    y = sosfilt(sos, sosfilt(sos, x)[::-1])[::-1]
    y = y[200:-200]
    y = std * (y - y.mean()) / y.std()
    tg = t0 + np.arange(y.size) / fs
    return CubicSpline(tg, y)


@dataclass
class Family:
    """A model family of the grid.

    Attributes
    ----------
    name : str
        Short name (record ids start with it).
    model_path : Path
        The declared model file (``fit`` reads it).
    truth : dict
        Truth values of the free parameters (differ from the declared defaults).
    channels : list of str
        Measured outputs.
    inputs : callable
        ``inputs(rng, t0, t1) -> {input: f(t)}``: the applied signals as functions of time.
    elements, coordinates : list of str
        Sites of element kinds (those with a stiffness are found in the model) and of loads.
    point : dict
        ``{coordinate: {other: arm}}``: a load at that coordinate acts at a point (lever arms).
    frequencies : dict
        Band of a flexible mode at each coordinate (Hz): ``(lo, hi)``.
    """

    name: str
    model_path: Path
    truth: dict
    channels: list
    inputs: Callable
    elements: list
    coordinates: list
    point: dict = field(default_factory=dict)
    frequencies: dict = field(default_factory=dict)
    #: coordinates where a constant load is observable through the measured channels
    static_visible: list = field(default_factory=list)
    #: record conditions ``[(length s, sampling Hz)]`` of this family (None: the grid's); the half car
    #: costs ~3-7x a small family per sample, so its records hold at most 6,000 samples
    conditions: list | None = None


def _road(rng, t0, t1):
    return {"w": band_signal(rng, t0, t1, 10.0, 0.004, 0.3)}


def _track(rng, t0, t1, speed: float = 20.0, lc: float = 9.5, lw: float = 1.25):
    lag = [0.0, 2 * lw, 2 * lc, 2 * lc + 2 * lw]
    f = band_signal(rng, t0 - max(lag) / speed - 1.0, t1, 8.0, 0.003, 0.3)
    return {f"w{i + 1}": (lambda tt, d=d: f(tt - d / speed)) for i, d in enumerate(lag)}


def _alignment(rng, t0, t1):
    return {"y_a": band_signal(rng, t0, t1, 6.0, 0.002, 0.3)}


def _torque(rng, t0, t1):
    return {"u": band_signal(rng, t0, t1, 15.0, 2.0, 0.2)}


FAMILIES: dict[str, Family] = {f.name: f for f in [
    Family("quarter_car", HERE / "grid_models" / "quarter_car.py", {"ks": 1.6e4, "cs": 1000.0},
           ["acc_body", "acc_wheel", "defl"], _road, ["susp"], ["z_s", "z_u"],
           frequencies={"z_s": (3.0, 6.0), "z_u": (4.0, 8.0)}, static_visible=["z_s", "z_u"]),
    Family("half_car", ROOT / "examples" / "dmu_trailer_vertical.py",
           {"ks": 0.9 * 461629.0, "cs": 1.15 * 61375.0, "kp": 1.1 * 1509460.0, "cp": 0.9 * 40800.0},
           ["acc_body_center", "acc_body_b1", "acc_body_b2", "acc_bogie1", "acc_bogie2"], _track,
           ["sec1", "prim1"], ["z_c", "z_b1"], point={"z_c": {"theta_c": -3.0}},
           frequencies={"z_c": (6.0, 10.0), "z_b1": (5.0, 9.0)},
           conditions=[(10.0, 500.0), (20.0, 300.0), (40.0, 150.0), (60.0, 100.0), (12.0, 400.0), (30.0, 200.0),
                       (50.0, 100.0), (16.0, 300.0), (10.0, 600.0), (25.0, 200.0)]),
    Family("wheelset", HERE / "grid_models" / "wheelset_lateral.py", {"kpy": 3.2e6, "kpsi": 2.4e6, "csy": 2.5e4},
           ["acc_wheelset", "yaw_rate", "acc_frame"], _alignment, ["prim_lat", "sec_lat"], ["y_b", "y_w"],
           frequencies={"y_b": (3.0, 6.0), "y_w": (4.0, 8.0)}),
    Family("drive", HERE / "grid_models" / "two_mass_drive.py", {"k": 240.0, "c": 0.3, "bl": 0.6},
           ["speed_motor", "speed_load", "torque_shaft"], _torque, ["shaft", "bearing_l"], ["theta_l", "theta_m"],
           frequencies={"theta_l": (4.0, 8.0), "theta_m": (4.0, 8.0)}, static_visible=["theta_l", "theta_m"]),
]}
