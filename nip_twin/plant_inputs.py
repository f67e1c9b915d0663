"""Plant inputs for the estimators: two streams combined by stamp, velocity and acceleration signals.
No ROS import (the monitor node's adapter is :mod:`nip_twin.nodes._inputs`).

* :class:`StampPairer` — x1 − x2 from two streams (two topics, or two fields a loader reads
  apart) by stamp: a sample of one side is paired with the other side's sample of the same
  stamp (within ``tolerance_ns``); samples of one side without a partner are dropped and
  counted (``unpaired``).
* :class:`DerivativeEstimator` — the online estimator run on the n-th time derivative of a
  displacement (n = 1 velocity, n = 2 acceleration: an accelerometer on a bearing housing),
  reporting the displacement's amplitude A = A_n / |λ|^n with λ = σ + iω from the tracked
  frequency and growth rate (:func:`nip_twin.signals.displacement_amplitude`). Frequency and
  growth rate are those of the displacement (the same for all derivatives); the amplitude is
  valid when the frequency is.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque


from .estimators import EstimatorConfig, OnlineVibrationEstimator, VibrationEstimate
from .signals import displacement_amplitude

__all__ = ["StampPairer", "DerivativeEstimator", "CONVERSION_TEXT"]

#: What a derivative's amplitude conversion is, in words (status and diagnostics).
CONVERSION_TEXT = {1: "displacement amplitude from velocity: A = A_v / |λ|, λ = σ + iω tracked",
                   2: "displacement amplitude from acceleration: A = A_a / |λ|², λ = σ + iω tracked"}


class StampPairer:
    """Pairs two streams of ``(t_ns, value)`` by stamp; ``add(side, t_ns, v)`` (side 0: x1,
    1: x2) returns the list of ``(t_ns, v1, v2)`` completed by it (the monitored x1 − x2 is
    v1 − v2; the live innovation from accelerometers needs both). Each side's stream is in
    order (out-of-order samples are passed through to the estimator's accounting unpaired);
    at most ``depth`` samples wait per side."""

    def __init__(self, tolerance_ns: int = 0, depth: int = 10000):
        self.tol = int(tolerance_ns)
        self.pending = (deque(), deque())
        self.depth = depth
        self.unpaired = [0, 0]
        self.paired = 0

    def add(self, side: int, t_ns: int, v: float) -> list:
        other = self.pending[1 - side]
        out = []
        while other and other[0][0] < t_ns - self.tol:      # older than any partner can be
            other.popleft()
            self.unpaired[1 - side] += 1
        if other and abs(other[0][0] - t_ns) <= self.tol:
            t_o, v_o = other.popleft()
            self.paired += 1
            t = t_ns if side == 0 else t_o
            out.append((t, v, v_o) if side == 0 else (t, v_o, v))
            return out
        mine = self.pending[side]
        mine.append((t_ns, v))
        if len(mine) > self.depth:
            mine.popleft()
            self.unpaired[side] += 1
        return out


class DerivativeEstimator(OnlineVibrationEstimator):
    """:class:`OnlineVibrationEstimator` on the ``derivative``-th time derivative of a
    displacement; ``estimate()`` reports the displacement amplitude (module docstring)."""

    def __init__(self, config: EstimatorConfig, derivative: int):
        if derivative not in (1, 2):
            raise ValueError(f"derivative = {derivative!r} is not allowed: 1 (velocity) or 2 (acceleration)")
        super().__init__(config)
        self.derivative = derivative

    def estimate(self) -> VibrationEstimate:
        e = super().estimate()
        sigma = e.growth_rate_per_s if e.growth_rate_valid else 0.0
        amp = displacement_amplitude(e.amplitude, e.frequency_Hz, sigma, self.derivative)
        # the noise floor and the amplitude's standard error convert by the same factor
        k = displacement_amplitude(1.0, e.frequency_Hz, sigma, self.derivative)
        return dataclasses.replace(e, amplitude=amp, noise_floor=e.noise_floor * k, amplitude_se=e.amplitude_se * k,
                                   amplitude_valid=bool(e.amplitude_valid and e.frequency_valid
                                                        and math.isfinite(amp)))
