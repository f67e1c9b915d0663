"""The synchronised twin's innovation, live: the monitor node's hook (docs/monitor.md "The
twin synchronised with the plant"). The science is :mod:`nip_twin.replay.sync`'s, one
revolution at a time on a buffer of the incoming x1 − x2 samples:

* the buffer holds the last two revolutions and 0.1 s (constant memory);
* once it reaches one revolution past the last restart t_k, the twin restarted at t_k from
  the record (:func:`~nip_twin.replay.sync.predict_revolution`, the state split from x1 − x2
  by :func:`~nip_twin.replay.sync.restart_state`) is compared with the revolution just
  received; the next restart is at t_k + τ;
* the mean squares of the innovation and of its floor (the sensor noise of the revolution,
  out of band, with :data:`~nip_twin.replay.sync.RESTART_RESOLUTION` of its RMS) are averaged
  with a forgetting of :data:`MEMORY_REVOLUTIONS` revolutions;
* a gap in the stamps (more than 1.5 sample periods, or a stamp not after the last) or a new
  operating point restarts the buffer (the history is the record's: a gap breaks it); within
  a gap-free run the buffer's times are the sample grid i/fs;
* from bearing accelerometers (``accelerations=True``, both a1 and a2 [m/s²] per sample,
  :meth:`LiveInnovation.add_pair`): the history and the restart state integrated in the band
  from them and the state refined against them, as offline
  (:func:`~nip_twin.replay.sync.synchronised_twin`); the innovation is that of a1 − a2, in
  displacement terms (divided by (2π f)² at the revolution's dominant frequency f: the ratio
  is unchanged). The band integration's edge (:func:`nip_twin.history.accel_margin_s`) is
  kept off both ends, so each revolution is scored that much later and the buffer holds that
  much more.

Cost: one revolution of the twin (≈ 2000 integrator steps at 2.5 kHz and 480 m/min) plus two
filters and a spectral peak per revolution; ``bench/bench_innovation.py`` measures it.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..history import accel_margin_s
from ..params import NipParameters
from .measure import dominant_frequency, noise_std
from .sync import MISMATCH_RATIO, RESTART_RESOLUTION, STATE_PERIODS, predict_revolution

__all__ = ["LiveInnovation", "attach", "unavailable", "status_fields", "diagnostic_text", "MEMORY_REVOLUTIONS"]

#: Forgetting of the innovation's running mean square [revolutions].
MEMORY_REVOLUTIONS = 10.0


class LiveInnovation:
    """The one-revolution-ahead innovation of a stream of x1 − x2 samples [m] (or, with
    ``accelerations``, of pairs of bearing accelerations a1, a2 [m/s²]) at the operating point
    ``set_parameters`` gives (module docstring)."""

    def __init__(self, sample_rate_Hz: float, band_Hz=(20.0, 300.0), accelerations: bool = False) -> None:
        self.fs = float(sample_rate_Hz)
        self.band_Hz = tuple(band_Hz)
        self.accelerations = bool(accelerations)
        self.params = None
        self.revolutions = 0
        # the band integration's edge on each side [s] (accelerations; 0 otherwise), as
        # predict_revolution keeps it: at the band's lowest frequency until a revolution has
        # given the dominant one
        self._edge_max = self._edge_at(self.band_Hz[0])
        self._edge = self._edge_max
        self._reset()

    def _edge_at(self, frequency_Hz: float) -> float:
        return 1.5 * accel_margin_s(frequency_Hz) + 0.05 if self.accelerations else 0.0

    def _reset(self) -> None:
        # the buffer: samples _first .. _first + _n − 1 of the run (one column, x1 − x2; or
        # two, a1 and a2)
        self._y = np.empty((4096, 2)) if self.accelerations else np.empty(4096)
        self._n = 0                    # (their times are the sample grid i / fs from the run's start)
        self._first = 0
        self._last = math.nan          # the last received stamp [s]
        self._count = 0                # samples since the run's start
        self._next = math.nan          # the next restart time
        self._e2 = self._f2 = self._w = 0.0

    def set_parameters(self, params) -> None:
        if params != self.params:
            self.params = params
            self._reset()

    @property
    def samples_held(self) -> int:
        """Samples in the history buffer since the last restart of the run (0 after a gap or
        a new operating point, then growing; trimmed to about two revolutions)."""
        return self._n

    @property
    def innovation_rms(self) -> float:
        """RMS of the recent innovations [m] (NaN before the first revolution)."""
        return math.sqrt(self._e2 / self._w) if self._w > 0 else math.nan

    @property
    def floor_rms(self) -> float:
        return math.sqrt(self._f2 / self._w) if self._w > 0 else math.nan

    @property
    def innovation_ratio(self) -> float:
        f = self.floor_rms
        return self.innovation_rms / f if f > 0 else math.nan

    @property
    def model_mismatch(self) -> bool:
        r = self.innovation_ratio
        return bool(math.isfinite(r) and r > MISMATCH_RATIO)

    def warm_up(self, params) -> None:
        """One restart on a synthetic record, at set-up: the first revolution in the sample
        path then pays no first-use import (scipy.interpolate) or just-in-time compilation
        of the integrator (numba: seconds where its cache is cold, e.g. a fresh install),
        which would stall the node's callbacks for that long."""
        f, fs = 80.0, 2500.0     # the record's own rate, not the node's: what compiles is the same
        half = 0.5 * STATE_PERIODS / f
        t0 = params.delay_s + 0.04
        t = np.arange(int((t0 + 2 * half) * fs) + 2) / fs
        predict_revolution(t, int(np.searchsorted(t, t0)), 4, params, f, y=1e-6 * np.sin(2 * np.pi * f * t))

    def add_pair(self, t: float, v1: float, v2: float) -> None:
        """One sample of two streams paired by stamp: with ``accelerations`` a1 and a2
        [m/s²]; otherwise two displacements x1, x2 [m], taken as x1 − x2."""
        if not self.accelerations:
            self.add_sample(t, v1 - v2)
            return
        if self.params is None:
            return
        t, v1, v2 = float(t), float(v1), float(v2)
        if math.isfinite(t) and math.isfinite(v1) and math.isfinite(v2):
            self._put(t, (v1, v2))

    def add_sample(self, t: float, y: float) -> None:
        """One sample: the same as ``add_block`` of one, without its arrays (the per-sample
        input's path: one call per message)."""
        if self.params is None:
            return
        if self.accelerations:
            raise ValueError("an accelerometer innovation needs a1 and a2 apart: add_pair(t, a1, a2)")
        t, y = float(t), float(y)
        if math.isfinite(t) and math.isfinite(y):
            self._put(t, y)

    def _put(self, t: float, row) -> None:
        """One finite sample (x1 − x2, or the pair a1, a2) after the last: written into the
        buffer in place (grown only when full), then the revolutions it completes."""
        self._restart_after_gap(t)
        if self._n == self._y.shape[0]:
            self._append(np.asarray(row, dtype=float).reshape((1,) + self._y.shape[1:]))
        else:
            self._y[self._n] = row
            self._n += 1
        self._count += 1
        self._last = t
        self._advance()

    def add_block(self, t, y) -> None:
        """A block of x1 − x2 samples (arrays of stamps [s] and values [m])."""
        if self.params is None:
            return
        if self.accelerations:
            raise ValueError("an accelerometer innovation needs a1 and a2 apart: add_pair(t, a1, a2)")
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        ok = np.isfinite(t) & np.isfinite(y)
        t, y = t[ok], y[ok]
        if t.size == 0:
            return
        h = 1.0 / self.fs
        self._restart_after_gap(float(t[0]))
        steps = np.diff(t)
        bad = (steps <= 0.0) | (steps > 1.5 * h)
        if bad.any():
            cut = int(np.flatnonzero(bad)[-1]) + 1
            self._reset()
            t, y = t[cut:], y[cut:]
        # times on the sample grid (absolute stamps of ~1.8e9 s carry 2e-7 s of rounding, too
        # coarse for the history's uniformity check); the stamps above decide the gaps, and
        # the grid is derived from the sample count, not stored
        self._append(y)
        self._count += y.size
        self._last = float(t[-1])
        self._advance()

    def _restart_after_gap(self, t: float) -> None:
        """A new run where ``t`` does not follow the last stamp by one sample period (1.5 of
        it at most): the history is broken there (both sample paths)."""
        if math.isfinite(self._last) and not (0.0 < t - self._last <= 1.5 / self.fs):
            self._reset()

    def _advance(self) -> None:
        """After new samples: the revolutions now complete, the buffer trimmed now and then."""
        h = 1.0 / self.fs
        tau = self.params.delay_s
        if not math.isfinite(self._next):
            # one revolution of history and a margin (and the integration's edge)
            self._next = self._first * h + tau + 0.1 + self._edge_max
        while (self._count - 1) * h >= self._next + max(tau, self._edge):
            if not self._revolution(tau):
                break                                 # more samples first (the integration's edge)
            self._next += tau
        need = int((2 * tau + 0.2 + 2 * self._edge_max) * self.fs)
        if self._n > 2 * need:                        # trimmed now and then, not per sample
            i = int(np.searchsorted(self._grid(), self._next - tau - 0.1 - self._edge_max))
            self._y[:self._n - i] = self._y[i:self._n]
            self._n -= i
            self._first += i

    def _append(self, y) -> None:
        """y after the buffer (grown by doubling: amortised constant cost per sample)."""
        end = self._n + y.shape[0]
        if end > self._y.shape[0]:
            grown = np.empty((max(2 * self._y.shape[0], end),) + self._y.shape[1:])
            grown[:self._n] = self._y[:self._n]
            self._y = grown
        self._y[self._n:end] = y
        self._n = end

    def _grid(self) -> np.ndarray:
        """The buffered samples' times [s]."""
        return (self._first + np.arange(self._n)) * (1.0 / self.fs)

    def _revolution(self, tau: float) -> bool:
        """The revolution from ``_next`` scored (or skipped: no frequency, a failed prediction);
        False where the samples do not yet reach the band integration's edge past it."""
        t = self._grid()
        if self.accelerations:
            a1, a2 = self._y[:self._n, 0], self._y[:self._n, 1]
            y = a1 - a2
        else:
            y = self._y[:self._n]
        k = int(np.searchsorted(t, self._next))
        n = int(round(tau * self.fs))
        if k + n >= t.size or k < 1:
            return True
        f = dominant_frequency(y, self.fs, self.band_Hz)
        if not (math.isfinite(f) and f > 0):
            return True
        edge = self._edge_at(f)
        self._edge = min(edge, self._edge_max)
        if t[k] + max(0.5 * STATE_PERIODS / f, edge) > t[-1]:
            return False                              # wait for the edge at this frequency
        if t[k] - self.params.delay_s - 0.03 - edge < t[0]:
            return True
        try:
            if self.accelerations:
                pred = predict_revolution(t, k, n, self.params, f, accel1=a1, accel2=a2)
            else:
                pred = predict_revolution(t, k, n, self.params, f, y=y)
        except ValueError:
            return True
        seg = y[k + 1:k + 1 + n]
        e = seg - pred
        s = noise_std(y, self.fs, self.band_Hz)
        # accelerations: in displacement terms at the revolution's frequency (ratio unchanged)
        to_m2 = (2 * math.pi * f) ** -4 if self.accelerations else 1.0
        lam = math.exp(-1.0 / MEMORY_REVOLUTIONS)
        self._e2 = lam * self._e2 + float(np.mean(e * e)) * to_m2
        self._f2 = lam * self._f2 + (s * s + (RESTART_RESOLUTION * float(np.std(seg))) ** 2) * to_m2
        self._w = lam * self._w + 1.0
        self.revolutions += 1
        return True


def unavailable(signal: str, derivative: int = 0, two_streams: bool = False) -> str:
    """Why a monitored signal has no live innovation ("" where it has one): the twin's
    state needs the nip displacement x1 − x2, or both bearing accelerations apart."""
    if signal != "x1_minus_x2":
        return "needs the x1 − x2 displacement signal or two accelerometers"
    if derivative == 2 and not two_streams:
        return "needs a1 and a2 apart: the two accelerometers on two topics (x2_topic)"
    if derivative not in (0, 2):
        return "not from velocities: needs x1 − x2 or two accelerometers"
    return ""


def attach(core, signal: str, sample_rate_Hz: float, samples: bool = True,
           accelerations: bool = False) -> Optional[LiveInnovation]:
    """A :class:`LiveInnovation` listening to a :class:`nip_twin.monitor.VibrationMonitor`
    (``core.add_listener``): told its operating points and, with ``samples``, every sample it
    receives, where the monitored signal is x1 − x2; None for other signals
    (:func:`unavailable`). ``samples=False``: the operating points only; the caller feeds the
    samples message by message (the monitor node, whose core gets them gathered into blocks:
    :mod:`nip_twin.nodes._feed`; the revolutions fire at message boundaries).
    ``accelerations``: the caller feeds a1 and a2 by :meth:`LiveInnovation.add_pair` (implies
    ``samples=False``: the core sees a1 − a2)."""
    if signal != "x1_minus_x2":
        return None
    live = LiveInnovation(sample_rate_Hz, accelerations=accelerations)
    live.warm_up(getattr(core, "params", None) or NipParameters.default())
    core.add_listener(live, samples=samples and not accelerations)
    return live


def status_fields(live: Optional[LiveInnovation]) -> tuple[float, float, bool]:
    """(innovation_rms [m], innovation_ratio, model_mismatch) for VibrationStatus (NaN, NaN,
    False where there is none yet)."""
    if live is None:
        return math.nan, math.nan, False
    return live.innovation_rms, live.innovation_ratio, live.model_mismatch


def diagnostic_text(live: Optional[LiveInnovation], why: str = "") -> str:
    """The innovation as one /diagnostics value (``why``: the reason where ``live`` is None,
    :func:`unavailable`)."""
    if live is None:
        return f"not computed ({why or unavailable('')})"
    if not live.revolutions:
        return "pending (two revolutions of samples at one operating point first)"
    source = " (from the bearing accelerations, in displacement terms)" if live.accelerations else ""
    return (f"{live.innovation_rms * 1e6:.4g} µm RMS one revolution ahead{source} = {live.innovation_ratio:.3g} "
            f"× the noise "
            f"floor over the last {MEMORY_REVOLUTIONS:g} revolutions"
            + (": MODEL MISMATCH" if live.model_mismatch else ": the twin follows the plant"))
