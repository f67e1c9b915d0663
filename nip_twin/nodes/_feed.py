"""The monitor node's samples gathered into blocks for its estimator (issue 22 item 3). No ROS import.

The online estimator admits each sample of a short block at once and runs its stages on the
stored samples when read (:meth:`nip_twin.estimators.online.OnlineVibrationEstimator.update_block`,
``DEFER_MAX``), but every call into the core still costs its per-message bookkeeping (the
accounting, the listeners, the regime): fewer, larger calls are cheaper. A DAQ message holds 10 ms (25 samples at 2.5 kHz, 100 at 10 kHz), one message per sample
holds one: :class:`CoalescedFeed` gathers the samples of consecutive messages and hands them to
:meth:`nip_twin.monitor.VibrationMonitor.add_block` as one block when ``block_samples`` are held or
when :meth:`CoalescedFeed.flush` is called — the node flushes before every status, summary and
change of the core, so what the monitor reports is what it would report fed message by message.

Only *regular* samples are held: finite stamps strictly after every stamp handed on before and
inside their message, finite values within the accounting's range
(:attr:`nip_twin.estimators.accounting.InputAccounting.MAX_ABS_VALUE`). For those the core's
per-message bookkeeping is the same for one call as for many (every sample accepted: the
out-of-order run ends, the arrival time is the last message's, passed as ``now``; the contact
flags as one array). Any other message (out of order, a duplicate stamp, a NaN) first flushes the
held samples and then goes to the core alone, as before, so its counting and the core's restart
after a run of out-of-order samples are unchanged. ``also`` (the live innovation,
:mod:`nip_twin.replay.live`) still gets every message as it arrives: its revolutions fire at
message boundaries.

``bench/bench_monitor_ingest.py`` measures the cost and checks that the estimates are identical
to the last bit to those of the per-message feed (``block_samples=0``) on a fixed input.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Optional

import numpy as np

from nip_twin.estimators.accounting import InputAccounting

__all__ = ["CoalescedFeed", "BLOCK_SAMPLES"]

#: samples held at most between two flushes (the status timer flushes first at 10 Hz: 1000 at 10 kHz)
BLOCK_SAMPLES = 4096
_MAX = InputAccounting.MAX_ABS_VALUE


class CoalescedFeed:
    """Feeds ``core`` (a VibrationMonitor) with ``add_sample`` / ``add_block`` calls gathered into
    blocks of up to ``block_samples`` (module docstring; 0 or 1: every call passed on at once).
    ``clock``: the core's clock (VibrationMonitor's default, ``time.monotonic``) for the arrival
    time of the held samples; ``also``: an object with ``add_sample(t, y)`` / ``add_block(t, y)``
    fed every message at once (or None)."""

    def __init__(self, core, block_samples: int = BLOCK_SAMPLES, also=None,
                 clock: Callable[[], float] = time.monotonic):
        self.core = core
        self.block_samples = int(block_samples)
        self.also = also
        self._clock = clock
        self._last_t = -math.inf      # the latest stamp handed on or held [s]
        self._now = math.nan          # arrival time of the last held message
        self._ts: list = []           # held single samples (floats, bools)
        self._vs: list = []
        self._ls: list = []
        self._parts: list = []        # held blocks: (t, v, lost or None)
        self._held = 0

    @property
    def held(self) -> int:
        """Samples held, not yet given to the core."""
        return self._held

    def add_sample(self, t: float, value: float, contact_lost: Optional[bool] = False) -> None:
        """One sample: ``t`` [s], ``value`` in signal units (as VibrationMonitor.add_sample)."""
        if self.also is not None:
            self.also.add_sample(t, value)
        if self.block_samples > 1 and t > self._last_t and -_MAX <= value <= _MAX and t - t == 0.0:
            if self._parts:
                self.flush()
            self._ts.append(t)
            self._vs.append(value)
            self._ls.append(bool(contact_lost))
            self._last_t = t
            self._now = self._clock()
            self._held += 1
            if self._held >= self.block_samples:
                self.flush()
            return
        self.flush()
        self.core.add_sample(t, value, contact_lost)
        if t > self._last_t:
            self._last_t = t

    def add_block(self, t: np.ndarray, values: np.ndarray, contact_lost=None) -> None:
        """A block of samples (1-D float arrays, as VibrationMonitor.add_block)."""
        if self.also is not None:
            self.also.add_block(t, values)
        n = t.size
        if (self.block_samples > 1 and n and t[0] > self._last_t and t[-1] - t[-1] == 0.0
                and (n == 1 or bool(np.all(t[1:] > t[:-1]))) and bool(np.all(np.abs(values) <= _MAX))):
            if self._ts:
                self.flush()
            self._parts.append((t, values, contact_lost))
            self._last_t = float(t[-1])
            self._now = self._clock()
            self._held += n
            if self._held >= self.block_samples:
                self.flush()
            return
        self.flush()
        self.core.add_block(t, values, contact_lost)
        with np.errstate(invalid="ignore"):
            ok = t[np.isfinite(t)]
        if ok.size:
            self._last_t = max(self._last_t, float(ok.max()))

    def flush(self) -> None:
        """Give the held samples to the core as one block."""
        if not self._held:
            return
        if self._ts:
            t, v, lost = np.array(self._ts), np.array(self._vs), np.array(self._ls, dtype=bool)
            self._ts, self._vs, self._ls = [], [], []
        else:
            parts = self._parts
            self._parts = []
            t = np.concatenate([p[0] for p in parts]) if len(parts) > 1 else parts[0][0]
            v = np.concatenate([p[1] for p in parts]) if len(parts) > 1 else parts[0][1]
            if all(p[2] is None for p in parts):
                lost = None
            else:
                lost = np.concatenate([np.zeros(p[0].size, dtype=bool) if p[2] is None
                                       else np.asarray(p[2], dtype=bool) for p in parts])
        self._held = 0
        self.core.add_block(t, v, lost, now=self._now)
