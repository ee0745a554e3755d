"""Wheel-rail contact from real profiles (issue 29): profiles, rigid contact geometry, tables,
equivalent conicity (EN 15302), Hertz ellipses and FASTSIM.  ``docs/wheel_rail.md`` has the method.

Modules: :mod:`.profiles_io` (SIMPACK/MiniProf/table readers, checks, smoothing), :mod:`.geometry`
(:class:`ContactGeometry`), :mod:`.table` (:class:`ContactTable`, splines, conicity),
:mod:`.tangential` (Kalker's coefficients, Hertz ellipse, FASTSIM).  Numerical only (numpy, scipy).
"""
from __future__ import annotations

from lagrange_gen.track.wheel_rail.profiles_io import DATA_DIR, Profile, RailProfile, WheelProfile, data_file, read_points
from lagrange_gen.track.wheel_rail.geometry import ContactGeometry, ContactPoint, ContactState, SideContact, parse_cant

__all__ = ["Profile", "WheelProfile", "RailProfile", "read_points", "DATA_DIR", "data_file",
           "ContactGeometry", "ContactState", "SideContact", "ContactPoint", "parse_cant"]
