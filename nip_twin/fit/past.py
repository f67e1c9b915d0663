"""The measured past of a record: the delayed model's history over one delay before a
segment start, from the record itself (no state held over a revolution is assumed).

The delayed term of the model is y(t − τ), y = x1 − x2 (docs/model.md eq. (17)), so a run
started at sample a of a record needs y and y' over [t_a − τ, t_a]. Both come from the
measured displacements: y smoothed and differentiated by a Savitzky–Golay filter
(``scipy.signal.savgol_filter``, window ``WINDOW`` samples, degree 4: flat to 1e-4 below
0.05 of the sample rate, where a nip's modes lie, and a noise gain below one), read between
samples by the cubic Hermite interpolant of (y, y').

(Minimal local form; nip_twin/history.py, when it lands, is the one home of this.)
"""

from __future__ import annotations

import numpy as np
from scipy import signal as sps

__all__ = ["MeasuredPast", "WINDOW"]

WINDOW = 9


class MeasuredPast:
    """y, y' of a record (samples ``y`` [m] at period ``ts`` [s]) as the DDE's past."""

    def __init__(self, y: np.ndarray, ts: float, delay_s: float):
        y = np.asarray(y, dtype=float)
        self.ts = float(ts)
        self.delay_s = float(delay_s)
        self.y = sps.savgol_filter(y, WINDOW, 4)
        self.yp = sps.savgol_filter(y, WINDOW, 4, deriv=1, delta=self.ts)
        #: first sample with a whole delay of measured past before it
        self.first = int(np.ceil(self.delay_s / self.ts - 1e-9)) + 1

    def at(self, a: int):
        """``past(theta) -> (y, y')`` for a run started at sample ``a`` (θ ∈ [−τ, 0] s)."""
        if a < self.first:
            raise ValueError(f"sample {a} has less than one delay ({self.delay_s:g} s) of record before it")
        y, yp, ts = self.y, self.yp, self.ts

        def past(theta):
            s = a + np.asarray(theta, dtype=float) / ts
            i = np.clip(np.floor(s).astype(np.int64), 0, y.size - 2)
            u = s - i
            h00, h10 = (1 + 2 * u) * (1 - u) ** 2, u * (1 - u) ** 2
            h01, h11 = u * u * (3 - 2 * u), u * u * (u - 1)
            val = h00 * y[i] + h10 * ts * yp[i] + h01 * y[i + 1] + h11 * ts * yp[i + 1]
            d00, d10 = 6 * u * u - 6 * u, 3 * u * u - 4 * u + 1
            d01, d11 = -6 * u * u + 6 * u, 3 * u * u - 2 * u
            der = (d00 * y[i] + d01 * y[i + 1]) / ts + d10 * yp[i] + d11 * yp[i + 1]
            return val, der

        return past
