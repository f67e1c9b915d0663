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
from scipy import stats

from ..params import NipParameters, ParameterError

__all__ = ["QUANTITIES", "DISPLACEMENTS", "Dataset", "FitError", "out_of_band_std"]

#: Quantities a dataset can carry (SI).
QUANTITIES = ("x1", "x2", "y", "v1", "v2", "a1", "a2", "force")
DISPLACEMENTS = ("x1", "x2", "y")
_UNIT = {"x1": "m", "x2": "m", "y": "m", "v1": "m/s", "v2": "m/s", "a1": "m/s^2", "a2": "m/s^2", "force": "N"}
#: The out-of-band noise floor's edge, as a fraction of the Nyquist frequency.
NOISE_EDGE = 0.6
#: Its top, below the band where a recorder's anti-alias filter may roll off.
NOISE_TOP = 0.95
#: Length of the Welch segments of the noise floor [s] (rounded to a power of two samples).
NOISE_SEGMENT_S = 0.4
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

        The oscillations of a nip lie well below a few hundred Hz; between ``NOISE_EDGE`` and
        ``NOISE_TOP`` of the Nyquist frequency a signal is noise, except for the lines of the
        vibration's high harmonics where the contact opens (a force clipped at zero). The
        floor is the **median** over that band of the Welch periodogram (Hann segments of
        ~0.4 s, half overlapping: bins of ~2.4 Hz at 2.5 kHz): a harmonic line covers a few
        bins and does not move a median, where it dominated a mean square (foreign rig 20:
        a growing record with 7 % of contact lost read a force floor of 162 N against the
        sensor's 50 N, and the fit weighted its force ten times too little). For white
        noise of variance σ² each bin is (σ² 2/fs) χ²_ν/ν with ν the Welch average's degrees
        of freedom, so σ² = median · fs / 2 / (median(χ²_ν)/ν). The fit whitens its residuals
        by this level and never by its own residuals, so a fit that leaves a signal
        unexplained says so (:data:`nip_twin.fit.solver.EXPLAINED_RATIO`)."""
        if quantity in self.noise:
            return float(self.noise[quantity])
        return out_of_band_std(self.signals[quantity], 1.0 / self.sample_period_s)


def out_of_band_std(x, fs: float) -> float:
    """White-noise std of samples ``x`` at ``fs`` [Hz] from the median of their Welch
    periodogram between ``NOISE_EDGE`` and ``NOISE_TOP`` of the Nyquist frequency
    (:meth:`Dataset.noise_estimate`)."""
    x = np.asarray(x, dtype=float)
    floor = 1e-12 * max(float(np.abs(x).max()), 1e-300)
    if x.size < 64:
        return max(math.sqrt(float(np.var(np.diff(x))) / 2), floor)
    nper = int(min(x.size, 2 ** max(6, round(math.log2(NOISE_SEGMENT_S * fs)))))
    f, pxx = sps.welch(x, fs=fs, window="hann", nperseg=nper, noverlap=nper // 2, detrend="constant")
    band = (f >= NOISE_EDGE * fs / 2) & (f <= NOISE_TOP * fs / 2)
    n_seg = 1 + (x.size - nper) // (nper - nper // 2)
    # Hann at half overlap: neighbouring segments correlate by 0.167 (Welch 1967); the
    # average's equivalent degrees of freedom 2K / (1 + 2 · 0.167²) for K >= 2 segments
    dof = 2.0 * n_seg / (1.0 + (2 * 0.167 ** 2 if n_seg > 1 else 0.0))
    bias = float(stats.chi2.median(dof) / dof)
    return max(math.sqrt(float(np.median(pxx[band])) * fs / 2 / bias), floor)
