"""Vehicle inputs: rail profiles sampled under every wheel, keyed by the model's input names."""
from __future__ import annotations

import math
from typing import Callable, Literal, Mapping, Optional, Tuple, Union

import numpy as np

from lagrange_gen.track._validation import ArrayLike, Band, SeedLike, _as_1d, _check_time, _child_rngs, _finite_scalar, _nonnegative, TrackError, _positive
from lagrange_gen.track.profiles import JointDipProfile, Profile, ZeroProfile
from lagrange_gen.track.spectra import TrackPSD, track_psd
from lagrange_gen.track.synthesis import random_profile

#: Rail sides, in the order used for seeding (left = side 1, right = side 2).
SIDES: Tuple[str, str] = ("left", "right")
#: Input directions a wheel channel can carry.  ``*_rate`` are time derivatives.
DIRECTIONS: Tuple[str, ...] = ("vertical", "alignment", "vertical_rate", "alignment_rate")
#: Default template for input names, e.g. ``eta_z_0_l`` (wheel 0, left rail, vertical).
DEFAULT_NAME_TEMPLATE = "eta_{d}_{wheel}_{s}"

_SIDE_ALIASES = {
    "left": "left", "l": "left", "1": "left",
    "right": "right", "r": "right", "2": "right",
}
_DIR_ALIASES = {
    "vertical": "vertical", "z": "vertical", "v": "vertical", "profile": "vertical",
    "alignment": "alignment", "y": "alignment", "lateral": "alignment",
    "horizontal": "alignment", "a": "alignment",
    "vertical_rate": "vertical_rate", "dz": "vertical_rate",
    "alignment_rate": "alignment_rate", "dy": "alignment_rate",
    "lateral_rate": "alignment_rate", "horizontal_rate": "alignment_rate",
}
_DIR_LETTER = {"vertical": "z", "alignment": "y", "vertical_rate": "dz", "alignment_rate": "dy"}


def _norm_side(value, name: str) -> str:
    key = str(value).strip().lower()
    if key not in _SIDE_ALIASES:
        raise TrackError(f"{name}: unknown rail side {value!r}; use 'left' or 'right'")
    return _SIDE_ALIASES[key]


def _norm_dir(value, name: str) -> str:
    key = str(value).strip().lower().replace("-", "_")
    if key not in _DIR_ALIASES:
        raise TrackError(
            f"{name}: unknown direction {value!r}; use one of {', '.join(DIRECTIONS)}"
        )
    return _DIR_ALIASES[key]


ProfileKey = Union[Tuple[str, str], Tuple[str, str, int]]
NamesSpec = Union[None, str, Mapping[Tuple[int, str, str], str], Callable[[int, str, str], Optional[str]]]


def vehicle_profiles(x_range: Tuple[float, float], *, depth: float = 0.0, rail_length: float = 25.0,
                     wavelength: float = 3.0, joint_offset: float = 0.0,
                     n_joints: Optional[int] = None, positive_down: bool = True,
                     vertical_psd=None, alignment_psd=None,
                     sigma_vertical: Optional[float] = None, sigma_alignment: Optional[float] = None,
                     vertical_mode: Literal["independent", "equal", "per_wheel"] = "independent",
                     alignment_mode: Literal["independent", "equal"] = "independent",
                     n_wheels: Optional[int] = None, seed: SeedLike = None, method: str = "fft",
                     band: Optional[Band] = None, dx: Optional[float] = None,
                     n_harmonics: int = 2000, amplitudes: str = "fixed",
                     max_wavenumber: Optional[float] = None) -> dict:
    """Build the spatial profiles of both rails (vertical and alignment).

    Vertical profile of a rail = joint dip (:class:`JointDipProfile`, the same
    on both rails, as in the paper) + random profile; alignment = random
    profile.  Random parts are drawn with independent streams derived from
    ``seed`` in a fixed order (vertical left, vertical right, alignment left,
    alignment right, then per-wheel vertical), so switching one component on
    or off does not change the others.

    Parameters
    ----------
    x_range : (float, float)
        Track interval (m) to cover.
    depth, rail_length, wavelength, joint_offset, n_joints, positive_down
        The deterministic dip, see :class:`JointDipProfile` (``depth=0``: none).
    vertical_psd, alignment_psd : TrackPSD, str, callable or None
        Spectra of the random vertical / alignment irregularities (None: none).
        Strings are resolved by :func:`track_psd` with the matching direction,
        e.g. ``'fra4'`` gives the class-4 profile or alignment spectrum.
    sigma_vertical, sigma_alignment : float, optional
        Standard deviations (m); None keeps the spectrum's own level.  The
        paper uses the same level (0.5-2 mm) for both.
    vertical_mode : {'independent', 'equal', 'per_wheel'}
        'independent': one random profile per rail; 'equal': both rails share
        one profile; 'per_wheel': an independent random profile under every
        wheel and rail (the paper's literal statement; requires ``n_wheels``).
    alignment_mode : {'independent', 'equal'}
        'independent' (paper): one alignment profile per rail; 'equal': the
        same for both rails (constant gauge).
    n_wheels : int, optional
        Number of wheelsets (only for ``vertical_mode='per_wheel'``).
    seed, method, band, dx, n_harmonics, amplitudes, max_wavenumber
        See :func:`random_profile`.

    Returns
    -------
    dict
        ``{(side, 'vertical'): Profile, (side, 'alignment'): Profile}`` for
        ``side`` in ('left', 'right'); with 'per_wheel' the vertical entries
        are ``(side, 'vertical', j)``.
    """
    vmode = str(vertical_mode).strip().lower()
    if vmode not in ("independent", "equal", "per_wheel"):
        raise TrackError(f"vertical_mode must be 'independent', 'equal' or 'per_wheel', got {vertical_mode!r}")
    amode = str(alignment_mode).strip().lower()
    if amode not in ("independent", "equal"):
        raise TrackError(f"alignment_mode must be 'independent' or 'equal', got {alignment_mode!r}")
    if vmode == "per_wheel":
        if isinstance(n_wheels, bool) or not isinstance(n_wheels, (int, np.integer)) or n_wheels < 1:
            raise TrackError(f"n_wheels must be a positive integer with vertical_mode='per_wheel', got {n_wheels!r}")
        n_wheels = int(n_wheels)
    else:
        n_wheels = 0
    depth = _nonnegative("depth", depth, "m")
    dip: Profile = (JointDipProfile(depth, rail_length, wavelength, offset=joint_offset,
                                    n_joints=n_joints, positive_down=positive_down)
                    if depth > 0 else ZeroProfile())
    if depth == 0:  # still validate the geometry arguments
        JointDipProfile(0.0, rail_length, wavelength, offset=joint_offset, n_joints=n_joints)
    vspec = None if vertical_psd is None else _psd_for("vertical_psd", vertical_psd, "vertical")
    aspec = None if alignment_psd is None else _psd_for("alignment_psd", alignment_psd, "alignment")
    rngs = _child_rngs(seed, 4 + 2 * n_wheels)

    def make(spec, sigma, rng, what):
        try:
            return random_profile(spec, x_range, sigma=sigma, seed=rng, method=method, band=band,
                                  dx=dx, n_harmonics=n_harmonics, amplitudes=amplitudes,
                                  max_wavenumber=max_wavenumber)
        except ValueError as exc:
            raise TrackError(f"{what}: {exc}") from None

    out: dict = {}
    zero = ZeroProfile()
    for i, side in enumerate(SIDES):
        if vmode == "per_wheel":
            for j in range(n_wheels):
                rnd = make(vspec, sigma_vertical, rngs[4 + 2 * j + i], "vertical_psd") if vspec else zero
                out[(side, "vertical", j)] = _combine(dip, rnd)
        else:
            src = 0 if vmode == "equal" else i
            if vspec is not None:
                rnd = out.get(("_rnd", src)) or make(vspec, sigma_vertical, rngs[src], "vertical_psd")
                out[("_rnd", src)] = rnd
            else:
                rnd = zero
            out[(side, "vertical")] = _combine(dip, rnd)
        asrc = 2 if amode == "equal" else 2 + i
        if aspec is not None:
            rnd = out.get(("_rnd", asrc)) or make(aspec, sigma_alignment, rngs[asrc], "alignment_psd")
            out[("_rnd", asrc)] = rnd
            out[(side, "alignment")] = rnd
        else:
            out[(side, "alignment")] = zero
    return {k: v for k, v in out.items() if k[0] != "_rnd"}


def _psd_for(name: str, spec, direction: str) -> TrackPSD:
    try:
        return track_psd(spec, direction)
    except ValueError as exc:
        raise TrackError(f"{name}: {exc}") from None


def _combine(a: Profile, b: Profile) -> Profile:
    if isinstance(a, ZeroProfile):
        return b
    if isinstance(b, ZeroProfile):
        return a
    return a + b


def _name_resolver(names: NamesSpec, n_wheels: int, rates: bool):
    """List of (wheel, side, direction, name) channels requested by ``names``."""
    dirs = DIRECTIONS if rates else DIRECTIONS[:2]
    if names is None:
        names = DEFAULT_NAME_TEMPLATE
    channels = []
    if isinstance(names, str):
        template = names
        for j in range(n_wheels):
            for side in SIDES:
                for d in dirs:
                    fields = dict(wheel=j, wheel1=j + 1, side=side, s=side[0],
                                  side_no=SIDES.index(side) + 1, direction=d, d=_DIR_LETTER[d])
                    try:
                        nm = template.format(**fields)
                    except (KeyError, IndexError, ValueError) as exc:
                        raise TrackError(
                            f"names: bad template {template!r} ({exc}); fields are "
                            "{wheel}, {wheel1}, {side}, {s}, {side_no}, {direction}, {d}"
                        ) from None
                    channels.append((j, side, d, nm))
    elif isinstance(names, Mapping):
        for key, nm in names.items():
            if not (isinstance(key, tuple) and len(key) == 3):
                raise TrackError(f"names: keys must be (wheel_index, side, direction) tuples, got {key!r}")
            j, side, d = key
            if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < n_wheels:
                raise TrackError(f"names: wheel index {j!r} in key {key!r} is not in 0..{n_wheels - 1}")
            channels.append((int(j), _norm_side(side, "names"), _norm_dir(d, "names"), nm))
    elif callable(names):
        for j in range(n_wheels):
            for side in SIDES:
                for d in dirs:
                    nm = names(j, side, d)
                    if nm is not None:
                        channels.append((j, side, d, nm))
    else:
        raise TrackError(f"names must be None, a format string, a mapping or a callable, got {names!r}")
    seen = {}
    for j, side, d, nm in channels:
        if not isinstance(nm, str) or not nm:
            raise TrackError(f"names: the input name for wheel {j}, {side}, {d} must be a non-empty string, got {nm!r}")
        if nm in seen:
            raise TrackError(f"names: input name {nm!r} is given to both {seen[nm]} and {(j, side, d)}")
        seen[nm] = (j, side, d)
    return channels


def wheel_inputs(t: ArrayLike, speed: float, wheel_positions: ArrayLike, profiles: Mapping,
                 names: NamesSpec = None, *, x0: float = 0.0, delay_alignment: bool = True,
                 rates: bool = False) -> dict:
    """Sample rail profiles under every wheel on the time vector ``t``.

    Wheel ``j`` at distance ``xi_j`` (m) behind the first wheelset is at track
    coordinate ``x_j(t) = x0 + C t - xi_j``, so it sees the irregularity
    ``z(x0 + C t - xi_j) = u_0(t - tau_j)`` with the delay ``tau_j = xi_j / C``.

    Parameters
    ----------
    t : array_like
        1-D, strictly increasing times (s), at least 2.
    speed : float
        Constant vehicle speed ``C`` (m/s), > 0.
    wheel_positions : array_like
        ``xi_j`` (m) of each wheelset behind the first (usually ``xi_0 = 0``).
    profiles : mapping
        ``{(side, 'vertical'|'alignment'): Profile}``, optionally overridden
        per wheel by ``(side, direction, j)`` keys (see :func:`vehicle_profiles`).
        Missing entries are the perfect track (zeros).
    names : str, mapping, callable or None
        Which input names to produce:

        * a format string with fields ``{wheel}`` (0-based), ``{wheel1}``
          (1-based), ``{side}`` ('left'/'right'), ``{s}`` ('l'/'r'),
          ``{side_no}`` (1/2), ``{direction}`` and ``{d}`` ('z', 'y', and 'dz',
          'dy' for rates): every wheel, side and direction;
          default :data:`DEFAULT_NAME_TEMPLATE` (``'eta_{d}_{wheel}_{s}'``);
        * a mapping ``{(wheel_index, side, direction): name}``: exactly these
          channels (directions: 'vertical', 'alignment', 'vertical_rate',
          'alignment_rate'; aliases 'z', 'y', 'lateral', 'l', 'r' accepted);
        * a callable ``(wheel_index, side, direction) -> name or None``.
    x0 : float
        Track coordinate of the first wheelset at ``t = 0`` (m).
    delay_alignment : bool, default True
        True: every wheel of a side sees the same alignment profile, delayed
        by ``tau_j``.  False: the literal reading "the same for all wheels on
        one side": identical signals, no delay.
    rates : bool, default False
        With a template or callable, also produce the time derivatives
        ``d/dt = C dz/dx`` ('vertical_rate', 'alignment_rate').

    Returns
    -------
    dict
        ``{input name: numpy array sampled on t}`` (m, or m/s for rates),
        usable as ``inputs=`` of ``lg.simulate``.
    """
    t = _check_time(t)
    c = _positive("speed", speed, "m/s")
    xi = _as_1d("wheel_positions", wheel_positions)
    x0 = _finite_scalar("x0", x0)
    if not isinstance(profiles, Mapping):
        raise TrackError(f"profiles must be a mapping {{(side, direction): Profile}}, got {profiles!r}")
    for key, prof in profiles.items():
        if not isinstance(prof, Profile):
            raise TrackError(f"profiles[{key!r}] must be a Profile, got {prof!r}")
    channels = _name_resolver(names, xi.size, rates)
    base = x0 + c * t
    zero = ZeroProfile()
    out = {}
    for j, side, d, nm in channels:
        kind = d.replace("_rate", "")
        prof = profiles.get((side, kind, j)) or profiles.get((side, kind)) or zero
        if isinstance(prof, ZeroProfile):
            out[nm] = np.zeros_like(t)
            continue
        x = base if (kind == "alignment" and not delay_alignment) else base - xi[j]
        out[nm] = c * prof.derivative(x) if d.endswith("_rate") else prof(x)
    return out


def vehicle_inputs(t: ArrayLike, speed: float, wheel_positions: ArrayLike, names: NamesSpec = None, *,
                   depth: float = 0.0, rail_length: float = 25.0, wavelength: float = 3.0,
                   joint_offset: float = 0.0, n_joints: Optional[int] = None,
                   positive_down: bool = True,
                   vertical_psd=None, alignment_psd=None,
                   sigma_vertical: Optional[float] = None, sigma_alignment: Optional[float] = None,
                   vertical_mode: Literal["independent", "equal", "per_wheel"] = "independent",
                   alignment_mode: Literal["independent", "equal"] = "independent",
                   delay_alignment: bool = True, rates: bool = False, x0: float = 0.0,
                   seed: SeedLike = None, method: str = "fft", band: Optional[Band] = None,
                   dx: Optional[float] = None, n_harmonics: int = 2000,
                   amplitudes: str = "fixed") -> dict:
    """Track-irregularity inputs of a vehicle, keyed by the model's input names.

    Builds the rail profiles with :func:`vehicle_profiles` over the track
    interval the wheels traverse and samples them under every wheel with
    :func:`wheel_inputs` (delay ``tau_j = xi_j / C``).  The paper's setting
    (joint dips of depth ``eta_B0`` symmetric on both rails, random vertical
    and alignment irregularities of equal level ``delta_eta``)::

        xi = [0.0, 1.85, 12.87, 14.72]   # illustrative wheelset positions (m)
        inputs = vehicle_inputs(t, C, xi, names,
                                depth=10e-3, vertical_psd="paper", alignment_psd="paper",
                                sigma_vertical=1e-3, sigma_alignment=1e-3, seed=1)
        result = lg.simulate(system, t, inputs=inputs)

    Parameters
    ----------
    t : array_like
        1-D strictly increasing times (s).
    speed : float
        Constant speed ``C`` (m/s), > 0.
    wheel_positions : array_like
        ``xi_j`` (m) of each wheelset behind the first.
    names : str, mapping, callable or None
        Input names, see :func:`wheel_inputs`.
    depth, rail_length, wavelength, joint_offset, n_joints, positive_down
        Deterministic joint dip (eq. (11)); ``depth=0`` (default) for none.
    vertical_psd, alignment_psd, sigma_vertical, sigma_alignment, vertical_mode, alignment_mode
        Random irregularities, see :func:`vehicle_profiles`.
    delay_alignment, rates, x0
        See :func:`wheel_inputs`.
    seed, method, band, dx, n_harmonics, amplitudes
        See :func:`random_profile`.  Without an explicit ``band`` each
        spectrum's default band is used, its upper edge lowered if needed to the
        Nyquist wavenumber of the time sampling ``pi / (C dt)`` (``dt`` the
        median step of ``t``) so that the sampled inputs are not aliased.

    Returns
    -------
    dict
        ``{input name: array over t}``.

    Raises
    ------
    TrackError (a ValueError)
        On bad arguments; the message names the argument.
    """
    t = _check_time(t)
    c = _positive("speed", speed, "m/s")
    xi = _as_1d("wheel_positions", wheel_positions)
    x0 = _finite_scalar("x0", x0)
    _name_resolver(names, xi.size, rates)  # validate names before the expensive part
    lo_shift = min(float(xi.min()), 0.0)
    hi_shift = max(float(xi.max()), 0.0)
    x_range = (x0 + c * t[0] - hi_shift, x0 + c * t[-1] - lo_shift)
    max_wn = None
    if band is None:
        dt = float(np.median(np.diff(t)))
        max_wn = math.pi / (c * dt) * (1.0 - 1e-9)
    profiles = vehicle_profiles(
        x_range, depth=depth, rail_length=rail_length, wavelength=wavelength,
        joint_offset=joint_offset, n_joints=n_joints, positive_down=positive_down,
        vertical_psd=vertical_psd, alignment_psd=alignment_psd,
        sigma_vertical=sigma_vertical, sigma_alignment=sigma_alignment,
        vertical_mode=vertical_mode, alignment_mode=alignment_mode, n_wheels=xi.size,
        seed=seed, method=method, band=band, dx=dx, n_harmonics=n_harmonics,
        amplitudes=amplitudes, max_wavenumber=max_wn,
    )
    return wheel_inputs(t, c, xi, profiles, names, x0=x0, delay_alignment=delay_alignment,
                        rates=rates)
