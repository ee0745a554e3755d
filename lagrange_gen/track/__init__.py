"""Track irregularities as known inputs of rail-vehicle models.

This module produces the *known inputs* (functions of time) that a
rail-vehicle model needs under each wheel: vertical irregularities of each
rail and horizontal (alignment) irregularities of each rail.  It has three
layers:

1. **Spectra** (:class:`TrackPSD` and subclasses): one-sided spatial power
   spectral densities ``S(Omega)`` with ``Omega`` in rad/m and ``S`` in
   m^2/(rad/m), so that the variance of the irregularity is
   ``integral_0^inf S(Omega) dOmega``.  Provided are the spectrum of the seed
   paper (Malik et al., a first-order filtered white noise, see
   :class:`PaperPSD`), the six FRA track classes (:class:`FRAPSD`) and the
   German low/high disturbance spectra (:class:`GermanPSD`).
2. **Spatial profiles** (:class:`Profile` and subclasses): a function of the
   track coordinate ``x`` (m).  :func:`deterministic_irregularity` is the
   joint dip of eq. (11) of the paper, :func:`random_irregularity` and
   :func:`random_profile` synthesise stationary random profiles from a
   spectrum (FFT or sum-of-harmonics, random phases).
3. **Vehicle inputs**: :func:`vehicle_inputs` (and the lower-level
   :func:`vehicle_profiles` / :func:`wheel_inputs`) sample the profiles under
   every wheel on a time vector, with the delay ``tau_j = xi_j / C`` of wheel
   ``j`` located ``xi_j`` behind the first wheelset, and return a dict keyed
   by the model's input names, directly usable as
   ``lg.simulate(system, t, inputs=...)``.

Sign convention of the vertical irregularity: as in the paper, ``eta`` is
positive **downwards** (a dip of depth ``d`` has ``eta = +d`` at its bottom);
pass ``positive_down=False`` to obtain rail-top elevation (positive up).
Random irregularities are zero-mean and symmetric, so the convention only
matters for the deterministic dip.

The reconstruction of the paper's formulas (the source text is extracted from
a PDF and its formulas are garbled) and all assumptions are documented in
``docs/track_inputs.md`` and in the docstrings of the submodules:
:mod:`.spectra` (layer 1), :mod:`.profiles` and :mod:`.synthesis` (layer 2),
:mod:`.vehicle` (layer 3); this package re-exports their public API.

A fourth layer models the flexible track itself (vehicle–track interaction,
``docs/studies/vehicle_track.md``): modal rails (:mod:`.rail`), a finite-element rail (:mod:`.fe_rail`), discrete sleeper supports
(:mod:`.supports`), moving Hertz contacts (:mod:`.contact`) and wheel/rail defects as contact
inputs (:mod:`.defects`).  These build :class:`lagrange_gen.Model` parts and import sympy.

A fifth, :mod:`.wheel_rail`, computes the wheel-rail contact geometry from real wheel and rail
profiles (:class:`WheelProfile`, :class:`RailProfile`, :class:`ContactGeometry`, contact tables,
EN 15302 conicity, FASTSIM; ``docs/wheel_rail.md``).
"""
from __future__ import annotations

from lagrange_gen.track._validation import TWO_PI, ArrayLike, Band, SeedLike, TrackError
from lagrange_gen.track.profiles import GridProfile, HarmonicProfile, JointDipProfile, Profile, ScaledProfile, SumProfile, ZeroProfile, deterministic_irregularity
from lagrange_gen.track.spectra import FRA_PARAMETERS, GERMAN_PARAMETERS, FRAPSD, CallablePSD, GermanPSD, PaperPSD, ScaledPSD, TrackPSD, fra_psd, frequency_band, german_psd, paper_psd, track_psd, wavelength_band
from lagrange_gen.track.synthesis import random_irregularity, random_profile
from lagrange_gen.track.rail import GRAVITY, EulerBernoulliRail, ModalRail, TimoshenkoRail
from lagrange_gen.track.fe_rail import FiniteElementRail
from lagrange_gen.track.supports import DiscreteSupports, uniform_positions
from lagrange_gen.track.contact import MovingContact, OneSidedLinear, linearised_hertz_stiffness
from lagrange_gen.track.defects import axle_delays, bump, dipped_joint, flat_depth, wheel_flat
from lagrange_gen.track.wheel_rail import ContactGeometry, ContactState, RailProfile, WheelProfile
from lagrange_gen.track.wheel_rail.table import ContactTable
from lagrange_gen.track.vehicle import DEFAULT_NAME_TEMPLATE, DIRECTIONS, SIDES, NamesSpec, ProfileKey, vehicle_inputs, vehicle_profiles, wheel_inputs

__all__ = [
    "TrackError",
    # spectra
    "TrackPSD",
    "PaperPSD",
    "FRAPSD",
    "GermanPSD",
    "ScaledPSD",
    "CallablePSD",
    "paper_psd",
    "fra_psd",
    "german_psd",
    "track_psd",
    "FRA_PARAMETERS",
    "GERMAN_PARAMETERS",
    "wavelength_band",
    "frequency_band",
    # profiles
    "Profile",
    "ZeroProfile",
    "JointDipProfile",
    "GridProfile",
    "HarmonicProfile",
    "SumProfile",
    "ScaledProfile",
    "deterministic_irregularity",
    "random_profile",
    "random_irregularity",
    # vehicle inputs
    "SIDES",
    "DIRECTIONS",
    "DEFAULT_NAME_TEMPLATE",
    "vehicle_profiles",
    "wheel_inputs",
    "vehicle_inputs",
    # flexible track (vehicle-track interaction, docs/studies/vehicle_track.md)
    "ModalRail",
    "EulerBernoulliRail",
    "TimoshenkoRail",
    "FiniteElementRail",
    "GRAVITY",
    "DiscreteSupports",
    "uniform_positions",
    "MovingContact",
    "OneSidedLinear",
    "linearised_hertz_stiffness",
    "flat_depth",
    "wheel_flat",
    "dipped_joint",
    "bump",
    "axle_delays",
    # wheel-rail contact from profiles (issue 29, docs/wheel_rail.md)
    "WheelProfile",
    "RailProfile",
    "ContactGeometry",
    "ContactState",
    "ContactTable",
]
