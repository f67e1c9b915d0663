"""One recording at one operating point, on arrays: what :func:`nip_twin.fit.fit` reads.

A :class:`Dataset` holds uniformly sampled signals in SI units by quantity name

=========  ======================================================  ========
quantity   meaning (docs/model.md)                                 unit
=========  ======================================================  ========
x1, x2     roll displacements from the static equilibrium          m
y          x1 − x2, the nip coordinate                             m
v1, v2     roll velocities                                         m/s
a1, a2     roll accelerations (bearing accelerometers)             m/s²
force      total contact force N (static N0 included), eq. (7)-(8) N
=========  ======================================================  ========

with the operating point of the record (speed, and where they differ from the base
parameters the thickness, the hold and the nominal load or penetration) and the noise
level of each signal (white, std in the signal's unit; estimated from the record's top
frequency band when not given).

The model run that is compared with a record starts from the record's own past
(:mod:`nip_twin.history`), so a record may begin mid-vibration; where ``initial`` is given,
from that state held over the past revolution (:class:`nip_twin.integrator.NipIntegrator`
with ``past="constant"``, as the recording generator :mod:`nip_twin.synthetic_plant` starts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal as sps

from ..params import NipParameters, ParameterError

__all__ = ["QUANTITIES", "DISPLACEMENTS", "Dataset", "FitError"]

#: Quantities a dataset can carry (SI).
QUANTITIES = ("x1", "x2", "y", "v1", "v2", "a1", "a2", "force")
DISPLACEMENTS = ("x1", "x2", "y")
_UNIT = {"x1": "m", "x2": "m", "y": "m", "v1": "m/s", "v2": "m/s", "a1": "m/s^2", "a2": "m/s^2", "force": "N"}
#: The out-of-band noise floor's edge, as a fraction of the Nyquist frequency.
NOISE_EDGE = 0.6
#: Largest relative spread of the sample steps accepted as uniform sampling.
_UNIFORM_RTOL = 1e-3


class FitError(ParameterError):
    """The data cannot determine what was asked (a free parameter, a dataset), or bad input."""


@dataclass(frozen=True)
class Dataset:
    """One record at one operating point (SI units throughout).

    t_s: sample times [s], uniform (the model starts at ``t_s[0]``); signals: quantity ->
    samples (table in the module docstring); speed_mps: surface speed [m/s];
    thickness_m, hold, nominal_force_N, nominal_penetration_m: the operating point where it
    differs from the base parameters (None: the base's); noise: quantity -> white-noise std
    [signal unit] (missing: estimated, :meth:`noise_estimate`); initial: the state
    (x1, v1, x2, v2) [m, m/s] at ``t_s[0]`` if known; fit_initial: fit the initial state as
    a nuisance parameter (default True; with ``initial`` given it is the start value).
    """

    t_s: np.ndarray
    signals: dict
    speed_mps: float
    thickness_m: float | None = None
    hold: str | None = None
    nominal_force_N: float | None = None
    nominal_penetration_m: float | None = None
    noise: dict = field(default_factory=dict)
    initial: tuple | None = None
    fit_initial: bool = True
    name: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        if t.ndim != 1 or t.size < 16:
            raise FitError(f"dataset {self.name!r}: t_s must be a 1-d array of at least 16 samples, got shape {t.shape}")
        step = np.diff(t)
        ts = float(np.median(step))
        if not (np.all(np.isfinite(t)) and ts > 0 and np.all(np.abs(step - ts) <= _UNIFORM_RTOL * ts)):
            raise FitError(f"dataset {self.name!r}: t_s must be finite, increasing and uniformly sampled "
                           f"(steps {step.min():g} .. {step.max():g} s); resample the record first")
        if not self.signals:
            raise FitError(f"dataset {self.name!r}: no signals; give at least one of {', '.join(QUANTITIES)}")
        sig = {}
        for q, x in self.signals.items():
            if q not in QUANTITIES:
                raise FitError(f"dataset {self.name!r}: unknown quantity {q!r}; known: {', '.join(QUANTITIES)}")
            a = np.asarray(x, dtype=float)
            if a.shape != t.shape or not np.all(np.isfinite(a)):
                raise FitError(f"dataset {self.name!r}: signal {q!r} must be {t.size} finite samples, "
                               f"got shape {a.shape}")
            sig[q] = a
        for q, s in self.noise.items():
            if q not in sig:
                raise FitError(f"dataset {self.name!r}: noise given for {q!r}, which is not among the signals")
            if not (isinstance(s, (int, float)) and math.isfinite(s) and s > 0):
                raise FitError(f"dataset {self.name!r}: noise[{q!r}] = {s!r} must be a positive std in {_UNIT[q]}")
        if not (isinstance(self.speed_mps, (int, float)) and math.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise FitError(f"dataset {self.name!r}: speed_mps = {self.speed_mps!r} must be > 0 [m/s]")
        if self.initial is not None:
            z = np.asarray(self.initial, dtype=float)
            if z.shape != (4,) or not np.all(np.isfinite(z)):
                raise FitError(f"dataset {self.name!r}: initial = {self.initial!r} must be 4 finite numbers "
                               "(x1 [m], v1 [m/s], x2 [m], v2 [m/s])")
        elif not self.fit_initial:
            raise FitError(f"dataset {self.name!r}: fit_initial=False needs the initial state (initial=...)")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "signals", sig)
        object.__setattr__(self, "noise", dict(self.noise))

    # ------------------------------------------------------------------ properties
    @property
    def sample_period_s(self) -> float:
        return float((self.t_s[-1] - self.t_s[0]) / (self.t_s.size - 1))

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def quantities(self) -> tuple[str, ...]:
        return tuple(self.signals)

    def operating_point(self, params: NipParameters) -> NipParameters:
        """``params`` at this record's operating point (speed, thickness, hold, load)."""
        changes = {"speed_mps": float(self.speed_mps)}
        for attr in ("thickness_m", "hold", "nominal_force_N", "nominal_penetration_m"):
            v = getattr(self, attr)
            if v is not None:
                changes[attr] = v
        try:
            return params.replace(**changes)
        except ParameterError as exc:
            raise FitError(f"dataset {self.name!r}: operating point not valid: {exc}") from exc

    def noise_estimate(self, quantity: str) -> float:
        """White-noise std of a signal: the given one, else its measured out-of-band floor.

        The oscillations of a nip lie well below a few hundred Hz; above the edge
        ``NOISE_EDGE`` of the Nyquist frequency a signal is noise alone. The monitor's noise
        floor (:class:`nip_twin.estimators.noise.NoiseFloor`: a Butterworth high-pass of order
        6 at that edge, with its noise bandwidth B_hp) gives the white noise's std from the
        high-passed signal v: σ² = mean(v²) fs / (2 B_hp). The fit whitens its residuals by
        this level and never by its own residuals, so a fit that leaves a signal unexplained
        says so (:data:`nip_twin.fit.solver.EXPLAINED_RATIO`)."""
        if quantity in self.noise:
            return float(self.noise[quantity])
        from ..estimators.noise import NoiseFloor

        x = self.signals[quantity]
        fs = 1.0 / self.sample_period_s
        nf = NoiseFloor(fs, NOISE_EDGE * fs / 2, 1.0, np.array([[1.0, 0, 0, 1.0, 0, 0]]))
        v = sps.sosfiltfilt(nf.highpass.sos, x - x.mean()) if x.size > 64 else np.diff(x)
        # sosfiltfilt applies |H|² : its output's mean square is N0 ∫|H|⁴, not N0 ∫|H|²
        h4 = _hp_fourth(fs, tuple(np.ravel(nf.highpass.sos)))
        level = float(np.mean(v[16:-16] ** 2)) if x.size > 64 else float(np.var(v)) / 2
        sd = math.sqrt(max(level, 0.0) * fs / (2 * h4)) if x.size > 64 else math.sqrt(level)
        floor = 1e-12 * max(float(np.abs(x).max()), 1e-300)
        return max(sd, floor)


def _hp_fourth(fs: float, sos: tuple) -> float:
    """∫_0^{fs/2} |H|⁴ df [Hz] of the high-pass (zero-phase: filtered forward and back)."""
    n = 2 ** 14
    f = (np.arange(n) + 0.5) * 0.5 * fs / n
    h = np.abs(sps.sosfreqz(np.reshape(sos, (-1, 6)), worN=f, fs=fs)[1]) ** 2
    return float(np.sum(h * h) * 0.5 * fs / n)
