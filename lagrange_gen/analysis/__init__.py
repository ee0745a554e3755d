"""Analysis of the linearised equations: modes, eigenvalue sweeps, critical speeds, frequency response.

* :mod:`~lagrange_gen.analysis.modes`: :func:`modes` (``lg.modes``), :class:`Mode`,
  :class:`LinearPoint` (``M, C, K`` lambdified once for many parameter sets);
* :mod:`~lagrange_gen.analysis.stability`: :func:`eigen_sweep` (root locus, frequency and damping
  against a parameter), :func:`critical_speed` (``lg.critical_speed``, linear),
  :func:`nonlinear_critical_speed` (ramp-down on a compiled system);
* :mod:`~lagrange_gen.analysis.friction`: the describing-function linearisation of smoothed
  friction (:func:`friction_params`: parameter overrides for the linear tools);
* :mod:`~lagrange_gen.analysis.frequency`: :func:`frf`, :func:`transmissibility`, :func:`response_psd`
  (output PSD and RMS under track spectra with the wheel delays) and :func:`ride_indices`;
* :mod:`~lagrange_gen.analysis.ride`: ride-comfort and running-safety indices (``lg.ride``);
* the command lines ``python -m lagrange_gen modes`` and ``critical-speed`` live in the cli wing
  (:mod:`lagrange_gen.cli.modes`, :mod:`lagrange_gen.cli.critical_speed`).
"""
from __future__ import annotations

from lagrange_gen.analysis.friction import equivalent_smoothing, friction_params
from lagrange_gen.analysis.frequency import ResponsePSD, StateSpaceModel, TrackExcitation, frf, response_psd, ride_indices, state_space_model, transmissibility, vehicle_excitations, wheel_excitation
from lagrange_gen.analysis.modes import LinearPoint, Mode, mode_table, modes, modes_of
from lagrange_gen.analysis.stability import CriticalSpeed, EigenSweep, RampDown, critical_speed, eigen_sweep, nonlinear_critical_speed

__all__ = ["Mode", "modes", "modes_of", "mode_table", "LinearPoint", "EigenSweep", "eigen_sweep",
           "CriticalSpeed", "critical_speed", "RampDown", "nonlinear_critical_speed", "equivalent_smoothing",
           "friction_params", "frf", "transmissibility", "response_psd", "ResponsePSD", "state_space_model",
           "StateSpaceModel", "TrackExcitation", "wheel_excitation", "vehicle_excitations", "ride_indices"]
