"""Frequency response of a model about its static equilibrium: FRF, transmissibility, response
PSD and RMS under track spectra, ride indices from the PSD.

The model is linearised about its static equilibrium under zero inputs
(:func:`lagrange_gen.runtime.linear.linearize`) into

    x' = A x + B0 w + B1 w' + B2 w''          (x = [q, q'_f], half DOF included)
    y  = C x + D0 w + D1 w' + D2 w''

where ``w`` are the model's inputs (their rates ``w'``, ``w''`` are the derivatives of the same
signals) and ``y`` the requested outputs (declared outputs, coordinates or element forces).
``A`` is ``lin.A``; ``B``, ``C`` and ``D`` are central differences of the evaluator's right-hand
side and outputs at the equilibrium (exact up to rounding for a linear model). The frequency
response matrix at ``s = j 2 pi f`` is

    H(s) = C (s I - A)^-1 (B0 + s B1 + s^2 B2) + D0 + s D1 + s^2 D2.

Track excitation: one irregularity profile ``z(x)`` with the one-sided spatial PSD ``S(Omega)``
(m^2/(rad/m), :mod:`lagrange_gen.track`) feeds the inputs ``w_i(t) = g_i d^k_i/dt^k_i z(V t - xi_i)``
of the wheels at ``xi_i`` behind the first one (delay ``tau_i = xi_i / V``), so the response to
it is ``H_tot(f) = sum_i H_i(f) g_i (j w)^k_i exp(-j w tau_i)`` and the one-sided response PSD
(units^2/Hz) is

    G_y(f) = H_tot(f) G_z(f) H_tot(f)^H,     G_z(f) = 2 pi S(2 pi f / V) / V   (= S_n(f/V) / V),

summed over independent profiles (left/right rails, vertical/alignment). ``S`` is zero outside
the spectrum's band (its ``default_band`` unless given), as in the synthesis of
:func:`lagrange_gen.track.random_profile`. RMS: ``sqrt(int G_y df)`` (trapezoidal rule).
The conventions and a worked example are in ``docs/frequency_response.md``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import DataError, ModelError

__all__ = ["StateSpaceModel", "state_space_model", "frf", "transmissibility", "TrackExcitation",
           "wheel_excitation", "vehicle_excitations", "input_psd", "ResponsePSD", "response_psd", "response_rms", "rms_vs_speed",
           "frequency_grid", "ride_indices"]

_TWO_PI = 2.0 * math.pi
_STEP = 1e-6          # relative central-difference step (times 1 + |value|)
_CHUNK_BYTES = 32e6   # memory of one batch of (s I - A) solves


# ----------------------------------------------------------------------------- the linear model
@dataclass
class StateSpaceModel:
    """``x' = A x + sum_k Bk w^(k)``, ``y = C x + sum_k Dk w^(k)`` (k = 0, 1, 2) about an equilibrium.

    Attributes
    ----------
    A : ndarray (nx, nx)
    B : ndarray (3, nx, nw)
        ``B[k]`` multiplies the k-th time derivative of the inputs.
    C : ndarray (ny, nx)
    D : ndarray (3, ny, nw)
    states, inputs, outputs : tuple of str
        Names of the states, of the model's inputs (columns) and of the outputs (rows).
    q0 : ndarray (n,)
        The equilibrium coordinates.
    params : ndarray
        The parameter vector (ordered as the evaluator's ``params``).
    name : str
        Model name.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple
    q0: np.ndarray
    params: np.ndarray
    name: str = "model"

    def input_index(self, names: Sequence[str] | str | None) -> list[int]:
        """Columns of the inputs ``names`` (all for None); ModelError on an unknown name."""
        return _pick(names, self.inputs, "input", self.name)

    def output_index(self, names: Sequence[str] | str | None) -> list[int]:
        """Rows of the outputs ``names`` (all for None); ModelError on an unknown name."""
        return _pick(names, self.outputs, "output", self.name)

    def response(self, f, inputs=None, outputs=None) -> np.ndarray:
        """``H`` (n_out, n_in, n_f) at the frequencies ``f`` (Hz, > 0); see :func:`frf`."""
        fr = check_frequencies(f)
        ii, oo = self.input_index(inputs), self.output_index(outputs)
        s = 1j * _TWO_PI * fr
        nx = self.A.shape[0]
        B = self.B[:, :, ii]
        C = self.C[oo]
        D = self.D[:, oo][:, :, ii]
        H = np.empty((len(oo), len(ii), fr.size), dtype=complex)
        eye = np.eye(nx)
        chunk = max(1, int(_CHUNK_BYTES // (16.0 * max(nx, 1) * max(nx + len(ii), 1))))
        for a in range(0, fr.size, chunk):
            sk = s[a:a + chunk]
            rhs = B[0][None] + sk[:, None, None] * B[1][None] + (sk ** 2)[:, None, None] * B[2][None]
            if nx:
                try:
                    X = np.linalg.solve(sk[:, None, None] * eye[None] - self.A[None], rhs)
                except np.linalg.LinAlgError:
                    bad = fr[a:a + chunk][0]
                    raise DataError(f"frequency response of {self.name!r}: s I - A is singular near "
                                    f"f = {bad:g} Hz (an undamped mode exactly on the grid); shift the "
                                    f"frequencies slightly") from None
                Y = np.einsum("oi,fij->foj", C, X)
            else:
                Y = np.zeros((sk.size, len(oo), len(ii)), dtype=complex)
            Y = Y + D[0][None] + sk[:, None, None] * D[1][None] + (sk ** 2)[:, None, None] * D[2][None]
            H[:, :, a:a + chunk] = np.moveaxis(Y, 0, -1)
        return H


def _pick(names, known: tuple, what: str, model: str) -> list[int]:
    if names is None:
        return list(range(len(known)))
    if isinstance(names, str):
        names = [names]
    out = []
    for nm in names:
        if not isinstance(nm, str) or nm not in known:
            raise ModelError(f"{nm!r} is not an {what} of {model!r}; its {what}s are "
                             f"{', '.join(known) or 'none'}")
        out.append(known.index(nm))
    if not out:
        raise ModelError(f"no {what} given for {model!r}; its {what}s are {', '.join(known) or 'none'}")
    return out


def check_frequencies(f) -> np.ndarray:
    """``f`` as a 1-D float array of finite frequencies > 0 Hz, else DataError naming the culprit."""
    try:
        fr = np.atleast_1d(np.asarray(f, dtype=float))
    except (TypeError, ValueError):
        raise DataError(f"frequencies must be numbers in Hz, got {f!r}") from None
    if fr.ndim != 1 or fr.size == 0:
        raise DataError(f"frequencies must be a non-empty 1-D array (Hz), got shape {fr.shape}")
    bad = ~np.isfinite(fr)
    if bad.any():
        raise DataError(f"frequencies must be finite: f[{int(np.argmax(bad))}] = {fr[bad][0]}")
    if np.any(fr <= 0):
        k = int(np.argmax(fr <= 0))
        raise DataError(f"frequencies must be > 0 Hz (the response about an equilibrium is taken at "
                        f"s = j 2 pi f, f > 0): f[{k}] = {fr[k]:g}")
    return fr


def _output_sources(ev, outputs) -> tuple[list[str], list[tuple[str, int]]]:
    """Names and (kind, index) of the requested outputs: declared outputs, coordinates, elements."""
    outs, coords, els = tuple(ev.outputs), tuple(ev.coordinates), tuple(ev.elements)
    if outputs is None:
        names = list(outs) if outs else list(coords)
    elif isinstance(outputs, str):
        names = [outputs]
    else:
        names = list(outputs)
    if not names:
        raise ModelError(f"no output given for {ev.name!r}")
    src = []
    for nm in names:
        if nm in outs:
            src.append(("output", outs.index(nm)))
        elif nm in coords:
            src.append(("coordinate", coords.index(nm)))
        elif nm in els:
            src.append(("element", els.index(nm)))
        else:
            raise ModelError(f"{nm!r} is not an output of {ev.name!r}: give a declared output "
                             f"({', '.join(outs) or 'none'}), a coordinate ({', '.join(coords) or 'none'}) "
                             f"or an element name for its force ({', '.join(els) or 'none'})")
    return [str(n) for n in names], src


def _evaluate(ev, p, X, W, WD, WDD, src) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand sides (nx, m) and the requested outputs (ny, m) at the m points (columns)."""
    m = X.shape[1]
    ny = len(src)
    if hasattr(ev, "signals") and hasattr(ev, "rates"):   # the batched numpy evaluator
        sig = ev.signals(0.0, X, W, WD, WDD, p)
        u, acc = sig["qd"], sig["qdd"]
        F = np.concatenate([u, acc[list(ev.full_index)]]) if ev.full_index else u
        rows = {"output": sig["outputs"], "coordinate": X[:ev.n], "element": sig["force"]}
        Y = np.array([np.broadcast_to(rows[k][i], (m,)) for k, i in src]).reshape(ny, m)
        return np.asarray(F, dtype=float), Y
    F = np.empty((ev.nx, m))
    Y = np.empty((ny, m))
    need_out = any(k == "output" for k, _ in src)
    need_el = any(k == "element" for k, _ in src)
    for j in range(m):
        args = (0.0, X[:, j], p, W[:, j], WD[:, j], WDD[:, j])
        F[:, j] = ev.rhs(*args)
        rows = {"coordinate": X[:ev.n, j],
                "output": ev.output_values(*args) if need_out else None,
                "element": ev.element_forces(*args) if need_el else None}
        Y[:, j] = [rows[k][i] for k, i in src]
    return F, Y


def state_space_model(eom, outputs=None, params: Mapping | np.ndarray | None = None, q0=None,
                      evaluator=None) -> StateSpaceModel:
    """The linear input-output model of ``eom`` about its static equilibrium under zero inputs.

    ``x' = A x + B0 w + B1 w' + B2 w''``, ``y = C x + D0 w + D1 w' + D2 w''``: ``A`` from
    :func:`lagrange_gen.runtime.linear.linearize`, the input and output matrices by central differences
    (step ``1e-6 (1 + |value|)``) of the evaluator at the equilibrium.

    Parameters
    ----------
    eom : EOM or Model
        From :func:`lagrange_gen.derivation.derive` (a Model is derived here).
    outputs : str or sequence of str, optional
        Declared output names, coordinate names (the displacement) or element names (the
        element force). Default: every declared output (the coordinates if there is none).
    params : dict or array, optional
        Parameter values by name (others keep their defaults), or a full vector.
    q0 : array, optional
        Starting point of the equilibrium search.
    evaluator : Evaluator, optional
        Default: :class:`~lagrange_gen.runtime.evaluators.NumpyEvaluator` of ``eom``.

    Raises
    ------
    ModelError
        Unknown output name or parameter.
    SimulationError
        No static equilibrium found (from :func:`lagrange_gen.runtime.linear.linearize`).
    """
    from lagrange_gen.derivation.eom import EOM
    from lagrange_gen.runtime.evaluators import NumpyEvaluator
    from lagrange_gen.runtime.linear import linearize
    from lagrange_gen.definition.model import Model

    if isinstance(eom, Model):
        from lagrange_gen.derivation.derive import derive

        eom = derive(eom)
    if not isinstance(eom, EOM):
        raise ModelError(f"the frequency response takes an EOM (lg.derive(model)), a Model or a "
                         f"StateSpaceModel, got {type(eom).__name__}")
    if getattr(eom, "contacts", ()):
        # the input and output columns are central differences of the free equations, which jump
        # with sign(v) at a contact's rest; the stuck projection of those columns is not implemented
        raise ModelError(f"the frequency response of {eom.name!r} is not available: its DryFriction contacts "
                         f"({', '.join(c.name for c in eom.contacts)}) need the stuck or sliding linearisation of "
                         f"the input columns too; use lg.linearize(eom, friction=...) / lg.modes for the modes")
    ev = evaluator if evaluator is not None else NumpyEvaluator(eom)
    names, src = _output_sources(ev, outputs)
    lin = linearize(eom, params, q0=q0, evaluator=ev)
    p = np.asarray(lin.params, dtype=float)
    nx, nw, n = ev.nx, len(ev.inputs), ev.n
    xe = np.zeros(nx)
    xe[:n] = lin.q0
    # columns: +-h on each state, then on each input value, rate, second rate
    m = nx + 3 * nw
    hx = _STEP * (1.0 + np.abs(xe))
    h = np.concatenate([hx, np.full(3 * nw, _STEP)])
    X = np.repeat(xe[:, None], 2 * m, axis=1)
    Wk = [np.zeros((nw, 2 * m)) for _ in range(3)]
    for j in range(m):
        for sgn, col in ((1.0, j), (-1.0, m + j)):
            if j < nx:
                X[j, col] += sgn * h[j]
            else:
                k, i = divmod(j - nx, nw)
                Wk[k][i, col] += sgn * h[j]
    F, Y = _evaluate(ev, p, X, Wk[0], Wk[1], Wk[2], src)
    dF = (F[:, :m] - F[:, m:]) / (2.0 * h)
    dY = (Y[:, :m] - Y[:, m:]) / (2.0 * h)
    if not (np.all(np.isfinite(dF)) and np.all(np.isfinite(dY))):
        raise DataError(f"the linearisation of {ev.name!r} about its equilibrium is not finite")
    B = np.stack([dF[:, nx + k * nw: nx + (k + 1) * nw] for k in range(3)])
    D = np.stack([dY[:, nx + k * nw: nx + (k + 1) * nw] for k in range(3)])
    return StateSpaceModel(A=np.asarray(lin.A, dtype=float), B=B, C=dY[:, :nx], D=D,
                           states=tuple(lin.states), inputs=tuple(ev.inputs), outputs=tuple(names),
                           q0=np.asarray(lin.q0, dtype=float), params=p, name=str(ev.name))


def _as_state_space(eom, outputs, params, q0, evaluator) -> StateSpaceModel:
    if isinstance(eom, StateSpaceModel):
        if params is not None or q0 is not None or evaluator is not None:
            raise ModelError("params, q0 and evaluator apply when linearising an EOM; a StateSpaceModel "
                             "is already linearised at its parameters")
        return eom
    return state_space_model(eom, outputs=outputs, params=params, q0=q0, evaluator=evaluator)


def frf(eom, inputs=None, outputs=None, f=None, params: Mapping | np.ndarray | None = None, *, q0=None,
        evaluator=None) -> np.ndarray:
    """Frequency response functions ``H[output, input, f]`` about the static equilibrium.

    ``H(j w) = C (j w I - A)^-1 (B0 + j w B1 - w^2 B2) + D0 + j w D1 - w^2 D2``, ``w = 2 pi f``:
    the complex amplitude of an output per unit amplitude of a harmonic input ``w = e^{j w t}``
    (its rates ``w'``, ``w''`` included), the other inputs held at zero.

    Parameters
    ----------
    eom : EOM or StateSpaceModel
        The equations (linearised here) or a :func:`state_space_model` (reused; its outputs are
        then the only ones available).
    inputs, outputs : str or sequence of str, optional
        Input names (default all) and outputs (declared outputs, coordinates or element names;
        default all declared outputs).
    f : float or array_like
        Frequencies (Hz), finite and > 0.
    params : dict or array, optional
        Parameter values (only with an EOM).

    Returns
    -------
    ndarray complex (n_outputs, n_inputs, n_f)

    Raises
    ------
    ModelError
        Unknown input or output name.
    DataError
        Frequencies missing, not finite or <= 0.
    """
    if f is None:
        raise DataError("frf needs the frequencies f (Hz, > 0)")
    fr = check_frequencies(f)
    ss = _as_state_space(eom, outputs, params, q0, evaluator)
    return ss.response(fr, inputs, outputs if isinstance(eom, StateSpaceModel) else None)


def transmissibility(eom, input: str, output: str, f, params: Mapping | np.ndarray | None = None, **kw) -> np.ndarray:
    """``|H(f)|`` of one output over one input (e.g. a body displacement over a base displacement).

    For a mass on a spring ``k`` and damper ``c`` over a moving base this is
    ``sqrt((1 + (2 zeta r)^2) / ((1 - r^2)^2 + (2 zeta r)^2))``, ``r = f / f_n``.

    Returns
    -------
    ndarray (n_f,)
    """
    if not isinstance(input, str) or not isinstance(output, str):
        raise ModelError(f"transmissibility takes one input name and one output name, got {input!r}, {output!r}")
    return np.abs(frf(eom, [input], [output], f, params, **kw)[0, 0])


# ----------------------------------------------------------------------------- track excitation
@dataclass(frozen=True)
class TrackExcitation:
    """One irregularity profile feeding several inputs, each delayed by its wheel position.

    Input ``i`` is ``w_i(t) = gain_i d^k_i/dt^k_i z(V t - xi_i)`` (``k_i = 0``: the profile itself,
    1: its rate), so its frequency factor is ``gain_i (j w)^k_i exp(-j w xi_i / V)``.

    Parameters
    ----------
    spectrum : TrackPSD, str or callable
        One-sided spatial PSD ``S(Omega)``, m^2/(rad/m) against rad/m (see
        :func:`lagrange_gen.track.track_psd`: ``'fra4'``, ``'german-low'``, ``'paper'``, ...).
    inputs : mapping
        ``{input name: xi}`` with ``xi`` the position (m) of the wheel behind the first one, or
        ``{input name: (xi, gain)}`` or ``(xi, gain, derivative)``.
    band : (float, float), optional
        Wavenumber band (rad/m) outside which ``S`` is zero; default the spectrum's
        ``default_band`` (what :func:`lagrange_gen.track.random_profile` synthesises).
    name : str, optional
        Label (default the spectrum's name).
    """

    spectrum: Any
    inputs: Mapping
    band: tuple | None = None
    name: str | None = None
    channels: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        from lagrange_gen.track import track_psd

        object.__setattr__(self, "spectrum", track_psd(self.spectrum))
        if not isinstance(self.inputs, Mapping) or not self.inputs:
            raise ModelError(f"TrackExcitation inputs must be a non-empty dict {{input name: wheel position xi (m)}}, "
                             f"got {self.inputs!r}")
        ch = []
        for nm, v in self.inputs.items():
            vals = tuple(v) if isinstance(v, (tuple, list)) else (v,)
            if not 1 <= len(vals) <= 3:
                raise ModelError(f"TrackExcitation input {nm!r}: give xi, (xi, gain) or (xi, gain, derivative), got {v!r}")
            xi, gain, k = (tuple(vals) + (1.0, 0)[len(vals) - 1:])[:3]
            try:
                xi, gain = float(xi), float(gain)
            except (TypeError, ValueError):
                raise ModelError(f"TrackExcitation input {nm!r}: xi and gain must be numbers, got {v!r}") from None
            if not (math.isfinite(xi) and math.isfinite(gain)):
                raise ModelError(f"TrackExcitation input {nm!r}: xi and gain must be finite, got {v!r}")
            if isinstance(k, bool) or k not in (0, 1, 2):
                raise ModelError(f"TrackExcitation input {nm!r}: derivative must be 0, 1 or 2, got {k!r}")
            ch.append((str(nm), xi, gain, int(k)))
        object.__setattr__(self, "channels", tuple(ch))
        if self.band is not None:
            from lagrange_gen.track.spectra import _resolve_band

            object.__setattr__(self, "band", _resolve_band(self.band, self.spectrum))
        if self.name is None:
            object.__setattr__(self, "name", str(self.spectrum.name))

    @property
    def wavenumber_band(self) -> tuple:
        """The band (rad/m) the spectrum is taken over."""
        return tuple(self.band) if self.band is not None else tuple(self.spectrum.default_band)


def wheel_excitation(spectrum, names: Sequence[str], wheel_positions: Sequence[float], band=None,
                     gain: float = 1.0) -> TrackExcitation:
    """A :class:`TrackExcitation` of the inputs ``names`` at the wheel positions ``xi`` (m), in order."""
    names, xs = list(names), list(np.atleast_1d(np.asarray(wheel_positions, dtype=float)))
    if len(names) != len(xs):
        raise ModelError(f"wheel_excitation: {len(names)} input names but {len(xs)} wheel positions")
    return TrackExcitation(spectrum, {nm: (x, gain) for nm, x in zip(names, xs)}, band=band)


def vehicle_excitations(wheel_positions: Sequence[float], names=None, *, vertical_psd=None, alignment_psd=None,
                        sigma_vertical: float | None = None, sigma_alignment: float | None = None,
                        vertical_mode: str = "independent", alignment_mode: str = "independent",
                        delay_alignment: bool = True, rates: bool = False, band=None,
                        inputs=None) -> list[TrackExcitation]:
    """The independent track profiles of :func:`lagrange_gen.track.vehicle_inputs`, as excitations.

    Same arguments and meaning as ``vehicle_inputs`` (input names from ``names``: a template such
    as ``'eta_{d}_{wheel}_{s}'``, a mapping ``{(wheel, side, direction): name}`` or a callable), so
    that the PSD computed here describes the inputs that function synthesises:

    * ``vertical_mode='independent'``: one vertical profile per rail (two excitations);
      ``'equal'``: one shared by both rails; ``'per_wheel'``: one per wheel and rail (no delay);
    * ``alignment_mode='independent'`` / ``'equal'`` likewise for the alignment;
    * wheel ``j`` sees its rail's profile delayed by ``xi_j / V`` (alignment undelayed with
      ``delay_alignment=False``); ``*_rate`` channels (``rates=True``) get the factor ``j w``;
    * ``sigma_*`` rescale the spectrum to that standard deviation over ``band`` (default the
      spectrum's band), as the synthesis does.

    Parameters
    ----------
    inputs : sequence of str, EOM or StateSpaceModel, optional
        Keep only the channels whose names are inputs of this model (a template names every wheel,
        side and direction).

    Returns
    -------
    list of TrackExcitation
    """
    from lagrange_gen.track import track_psd
    from lagrange_gen.track.vehicle import _name_resolver

    xi = [float(x) for x in np.atleast_1d(np.asarray(wheel_positions, dtype=float))]
    if not xi or not all(math.isfinite(x) for x in xi):
        raise ModelError(f"wheel_positions must be finite numbers (m), got {wheel_positions!r}")
    vmode, amode = str(vertical_mode).strip().lower(), str(alignment_mode).strip().lower()
    if vmode not in ("independent", "equal", "per_wheel"):
        raise ModelError(f"vertical_mode must be 'independent', 'equal' or 'per_wheel', got {vertical_mode!r}")
    if amode not in ("independent", "equal"):
        raise ModelError(f"alignment_mode must be 'independent' or 'equal', got {alignment_mode!r}")
    known = _input_names(inputs)
    specs = {}
    for kind, psd, sigma in (("vertical", vertical_psd, sigma_vertical), ("alignment", alignment_psd, sigma_alignment)):
        if psd is not None:
            sp_ = track_psd(psd, kind)
            specs[kind] = sp_ if sigma is None else sp_.scaled_to(float(sigma), band)
    groups: dict = {}
    for j, side, d, nm in _name_resolver(names, len(xi), rates):
        if known is not None and nm not in known:
            continue
        kind, k = d.replace("_rate", ""), int(d.endswith("_rate"))
        if kind not in specs:
            continue
        mode = vmode if kind == "vertical" else amode
        key = (kind,) if mode == "equal" else (kind, side, j) if mode == "per_wheel" else (kind, side)
        pos = 0.0 if mode == "per_wheel" or (kind == "alignment" and not delay_alignment) else xi[j]
        groups.setdefault(key, {})[nm] = (pos, 1.0, k)
    if not groups:
        raise ModelError("vehicle_excitations: no input is excited (give vertical_psd and/or alignment_psd, and "
                         "names that match the model's inputs)")
    return [TrackExcitation(specs[key[0]], chans, band=band, name=" ".join(str(p) for p in key))
            for key, chans in groups.items()]


def _input_names(inputs) -> set | None:
    if inputs is None:
        return None
    if isinstance(inputs, StateSpaceModel):
        return set(inputs.inputs)
    if hasattr(inputs, "inputs") and hasattr(inputs, "q"):           # an EOM
        return {f.func.__name__ for f in inputs.inputs}
    return {str(n) for n in inputs}


def _check_speed(speed) -> float:
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise DataError(f"speed must be a number (m/s), got {speed!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise DataError(f"speed must be finite and > 0 m/s, got {speed!r}")
    return v


def input_psd(excitation: TrackExcitation, f, speed: float) -> np.ndarray:
    """Temporal one-sided PSD of the profile, m^2/Hz: ``G(f) = 2 pi S(2 pi f / V) / V`` in the band."""
    fr = check_frequencies(f)
    v = _check_speed(speed)
    om = _TWO_PI * fr / v
    lo, hi = excitation.wavenumber_band
    G = np.zeros_like(fr)
    inb = (om >= lo) & (om <= hi)
    if inb.any():
        G[inb] = _TWO_PI * np.asarray(excitation.spectrum(om[inb]), dtype=float) / v
    if not np.all(np.isfinite(G)) or np.any(G < 0):
        raise DataError(f"the {excitation.name} spectrum is not finite and >= 0 on the frequency grid")
    return G


def frequency_grid(speed: float, excitations, n: int = 4000, f_max: float | None = None) -> np.ndarray:
    """A log-spaced grid (Hz) of ``n`` points over the excitations' bands seen at ``speed``.

    The band edges ``V Omega / (2 pi)`` are included; a band starting at ``Omega = 0`` starts the
    grid four decades below its top (``f_max`` overrides the top).
    """
    v = _check_speed(speed)
    exc = _excitations(excitations)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise DataError(f"frequency_grid: n must be an integer >= 2, got {n!r}")
    edges = np.array([b for e in exc for b in e.wavenumber_band]) * v / _TWO_PI
    hi = float(edges.max()) if f_max is None else float(f_max)
    pos = edges[edges > 0]
    lo = float(pos.min()) if edges.min() > 0 else 1e-4 * hi   # a band from 0: four decades below the top
    if not (math.isfinite(hi) and hi > lo):
        raise DataError(f"frequency_grid: empty band ({lo:g} .. {hi:g} Hz)")
    g = np.geomspace(lo, hi, int(n))
    return np.unique(np.concatenate([g, edges[(edges >= lo) & (edges <= hi)]]))


def _excitations(excitation) -> list[TrackExcitation]:
    exc = [excitation] if isinstance(excitation, TrackExcitation) else list(excitation or [])
    if not exc or not all(isinstance(e, TrackExcitation) for e in exc):
        raise ModelError("excitation must be a TrackExcitation (or a list of independent ones), got "
                         f"{excitation!r}")
    return exc


@dataclass
class ResponsePSD:
    """One-sided response PSDs of outputs under independent track excitations.

    Attributes
    ----------
    f : ndarray (n_f,)
        Frequencies, Hz.
    outputs : tuple of str
    psd : ndarray (n_out, n_f)
        ``G_y(f)``, (output unit)^2/Hz, summed over the excitations.
    transfer : ndarray complex (n_exc, n_out, n_f)
        ``H_tot`` of each excitation (output per unit profile, wheel delays included).
    input_psd : ndarray (n_exc, n_f)
        ``G_z(f)`` of each profile, m^2/Hz.
    speed : float
        m/s.
    """

    f: np.ndarray
    outputs: tuple
    psd: np.ndarray
    transfer: np.ndarray
    input_psd: np.ndarray
    speed: float

    def __getitem__(self, name: str) -> np.ndarray:
        """The PSD of output ``name``."""
        return self.psd[_pick(name, self.outputs, "output", "the response")[0]]

    @property
    def csd(self) -> np.ndarray:
        """Cross-spectral matrix ``sum_e H_e G_e H_e^H`` (n_out, n_out, n_f), complex."""
        return np.einsum("eof,epf,ef->opf", self.transfer, self.transfer.conj(), self.input_psd)

    def rms(self, name: str | None = None, band: tuple | None = None):
        """RMS ``sqrt(int G_y df)`` (trapezoidal), of one output or a dict of all."""
        m = np.ones(self.f.size, bool)
        if band is not None:
            m = (self.f >= float(band[0])) & (self.f <= float(band[1]))
            if m.sum() < 2:
                raise DataError(f"fewer than 2 frequencies inside band {band!r}")
        if self.f[m].size < 2:
            raise DataError("the RMS needs at least 2 frequencies")
        vals = {o: float(math.sqrt(max(_trapz(self.psd[i, m], self.f[m]), 0.0)))
                for i, o in enumerate(self.outputs)}
        return vals if name is None else vals[self.outputs[_pick(name, self.outputs, "output", "the response")[0]]]


def _trapz(y, x) -> float:
    fn = getattr(np, "trapezoid", None) or np.trapz
    return float(fn(y, x))


def response_psd(eom, outputs=None, excitation=None, speed: float | None = None, f=None,
                 params: Mapping | np.ndarray | None = None, **kw) -> ResponsePSD:
    """Response PSDs of ``outputs`` under track irregularities at constant ``speed``.

    ``G_y(f) = sum_e |H_tot,e(f)|^2 G_z,e(f)`` with ``H_tot,e = sum_i H_i g_i (j w)^k_i
    exp(-j w xi_i / V)`` over the inputs the profile ``e`` feeds (see the module docstring).
    Inputs no excitation names are held at zero.

    Parameters
    ----------
    eom : EOM or StateSpaceModel
    outputs : str or sequence of str, optional
        As for :func:`frf`.
    excitation : TrackExcitation or list of TrackExcitation
        Independent profiles (e.g. vertical left and right rails).
    speed : float
        Vehicle speed V, m/s.
    f : array_like, optional
        Frequencies (Hz, > 0); default :func:`frequency_grid` (4000 log-spaced points over the bands).
    params : dict or array, optional

    Returns
    -------
    ResponsePSD
        ``.psd`` (n_out, n_f) in (unit)^2/Hz, ``.rms()``.

    Raises
    ------
    ModelError
        Unknown input (in an excitation) or output name.
    DataError
        Bad frequencies or speed.
    TrackError
        Unknown spectrum name.
    """
    if speed is None:
        raise DataError("response_psd needs the speed (m/s)")
    v = _check_speed(speed)
    exc = _excitations(excitation)
    fr = frequency_grid(v, exc) if f is None else check_frequencies(f)
    ss = _as_state_space(eom, outputs, params, kw.pop("q0", None), kw.pop("evaluator", None))
    if kw:
        raise ModelError(f"response_psd: unexpected keyword(s) {', '.join(kw)}")
    oo = outputs if isinstance(eom, StateSpaceModel) else None
    used = sorted({c[0] for e in exc for c in e.channels})
    ss.input_index(used)
    H = ss.response(fr, used, oo)                      # (n_out, n_used, n_f)
    w = _TWO_PI * fr
    T = np.zeros((len(exc), H.shape[0], fr.size), dtype=complex)
    G = np.zeros((len(exc), fr.size))
    for e, ex in enumerate(exc):
        for nm, xi, gain, k in ex.channels:
            T[e] += H[:, used.index(nm)] * (gain * (1j * w) ** k * np.exp(-1j * w * xi / v))[None]
        G[e] = input_psd(ex, fr, v)
    psd = np.einsum("eof,ef->of", np.abs(T) ** 2, G)
    names = ss.outputs if oo is None else tuple(ss.outputs[i] for i in ss.output_index(oo))
    return ResponsePSD(f=fr, outputs=tuple(names), psd=psd, transfer=T, input_psd=G, speed=v)


def response_rms(eom, outputs=None, excitation=None, speed: float | None = None, f=None,
                 params: Mapping | np.ndarray | None = None, **kw) -> dict:
    """``{output: RMS}`` from :func:`response_psd` (``sqrt(int G_y df)``)."""
    return response_psd(eom, outputs, excitation, speed, f, params, **kw).rms()


def rms_vs_speed(eom, outputs, excitation, speeds: Sequence[float], f=None, *,
                 speed_parameter: str | None = None, params: Mapping | None = None) -> dict:
    """RMS of ``outputs`` against speed: ``{output: ndarray (n_speeds,)}``.

    The model is linearised once, unless ``speed_parameter`` names a model parameter that is
    the speed (creep forces, e.g. ``"V"``): then it is re-linearised at each speed with that
    parameter set to it. ``f`` (default :func:`frequency_grid` at each speed) as for
    :func:`response_psd`.
    """
    sp_ = [_check_speed(v) for v in np.atleast_1d(np.asarray(speeds, dtype=float))]
    if not sp_:
        raise DataError("rms_vs_speed needs at least one speed")
    base = dict(params or {})
    if speed_parameter is not None and isinstance(eom, StateSpaceModel):
        raise ModelError("speed_parameter needs the EOM (it is re-linearised at each speed)")
    ss = None if speed_parameter is not None else _as_state_space(eom, outputs, base or None, None, None)
    out: dict = {}
    for k, v in enumerate(sp_):
        model = ss if ss is not None else state_space_model(eom, outputs, {**base, speed_parameter: v})
        res = response_psd(model, outputs if isinstance(eom, StateSpaceModel) else None, excitation, v, f)
        for name, val in res.rms().items():
            out.setdefault(name, np.empty(len(sp_)))[k] = val
    return out


# ----------------------------------------------------------------------------- ride from the PSD
def ride_indices(eom, output: str, speed: float, excitation, f=None, direction: str = "vertical",
                 weighting: str | None = None, params: Mapping | np.ndarray | None = None, **kw) -> dict:
    """Ride indices of an acceleration output (m/s^2) from its response PSD under a track spectrum.

    * ``rms``: unweighted RMS, m/s^2;
    * ``a_w``: ISO 2631-1 weighted RMS ``sqrt(int |W|^2 G df)`` (:func:`lagrange_gen.analysis.ride.weighted_rms_psd`),
      weighting ``Wk`` vertical, ``Wd`` lateral unless ``weighting`` names another
      (``"Wb"`` for EN 12299's vertical comfort weighting);
    * ``sperling``: Sperling's ``Wz = (2 int (100 |B|)^2 G df)^0.15``
      (:func:`lagrange_gen.analysis.ride.sperling_psd`, vertical or lateral ``B``), on 0.5..30 Hz
      where the grid covers it.

    Parameters
    ----------
    eom : EOM or StateSpaceModel
    output : str
        An acceleration output (m/s^2), e.g. the floor acceleration over a bogie.
    speed, excitation, f, params
        As for :func:`response_psd`.
    direction : {"vertical", "lateral"}

    Returns
    -------
    dict
        ``{"rms", "a_w", "weighting", "sperling", "psd": ResponsePSD}``.
    """
    from lagrange_gen.analysis import ride

    if not isinstance(output, str):
        raise ModelError(f"ride_indices takes one output name, got {output!r}")
    d = str(direction).strip().lower()
    if d not in ("vertical", "lateral", "z", "y"):
        raise ModelError(f"direction must be 'vertical' or 'lateral', got {direction!r}")
    d = "vertical" if d in ("vertical", "z") else "lateral"
    wname = weighting or ("Wk" if d == "vertical" else "Wd")
    res = response_psd(eom, [output], excitation, speed, f, params, **kw)
    fr, g = res.f, res.psd[0]
    band = None
    lo, hi = max(0.5, fr[0]), min(ride.SPERLING_UPPER_HZ, fr[-1])
    if ((fr >= lo) & (fr <= hi)).sum() >= 2:
        band = (lo, hi)
    return {"rms": res.rms(output), "a_w": ride.weighted_rms_psd(wname, fr, g), "weighting": wname,
            "sperling": ride.sperling_psd(fr, g, d, band=band), "psd": res}
