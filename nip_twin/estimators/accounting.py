"""Input accounting of the estimators: which samples are used, and the counts of those not.

One step, :meth:`InputAccounting.admit`, decides for each sample ``(t, x)`` (timestamp in s,
value in signal units), in order; the sample path calls it per sample and the block path for
every sample that is not *ordinary* (see below), so both paths count alike by construction:

* a NaN/inf timestamp or value (or ``|value| > MAX_ABS_VALUE`` = 1e150, whose square would
  overflow) is skipped and counted (``samples_nonfinite``);
* a timestamp not strictly greater than the last accepted one (duplicate or out of order) is
  skipped and counted (``samples_out_of_order``);
* the first accepted sample starts the stream (:data:`START`); a step to the last accepted
  sample longer than ``max_gap_s`` restarts it there (:data:`START`, counted in ``resets``);
* a shorter step is bridged (:data:`CONTINUE`: the filters treat the sample as the next
  uniform one);
* in either kind of step the samples never received are counted (``samples_missing``: a step
  of round(dt·fs) = k > 1 sample periods counts k − 1, less the samples that did arrive inside
  it with a finite stamp but were skipped as non-finite), so samples lost in transport (a
  queue overflow, a gap in the stamps) are counted where they happen, whatever the gap's
  length, and are not confused with bad values or with a wrong rate of the stamps.

A sample is *ordinary* when the step admits it with no count but ``samples_seen``: its value
is finite and its step to the previous sample ``dt`` satisfies ``0 < dt``, ``round(dt·fs) <=
1`` and ``dt <= max_gap_s``, the previous sample was accepted, and no skipped sample lies in
between. :meth:`InputAccounting.admit_block` tests that vectorised (:meth:`ordinary`, one
expression for scalars and arrays) and runs :meth:`admit` on the others only.
"""

from __future__ import annotations

import math

import numpy as np

#: :meth:`InputAccounting.admit` verdicts
SKIP, CONTINUE, START = 0, 1, 2


class InputAccounting:
    """Stream state (last accepted time, started) and the input counters; base class of the
    online estimator, whose counters are thus its own attributes."""

    #: larger |value| counts as non-finite (its square would overflow)
    MAX_ABS_VALUE = 1e150

    def __init__(self, sample_rate_Hz: float, max_gap_s: float):
        self._fs = float(sample_rate_Hz)
        self._max_gap = float(max_gap_s)
        self.samples_seen = 0
        self.samples_nonfinite = 0
        self.samples_out_of_order = 0
        self.samples_missing = 0
        self.resets = 0
        self.forget_stream()

    def forget_stream(self) -> None:
        """Counters kept; the next accepted sample starts a new stream (any timestamp)."""
        self._started = False
        self.t_last = -math.inf
        self._skipped_inside = 0  # non-finite samples with a finite stamp since the last accepted
        self.missing_in_run = 0   # samples_missing since the stream last (re)started
        self.skipped_in_run = 0   # non-finite samples with a finite stamp inside that run
        self.holes_in_run = 0     # gaps of the stamps (≥ 1 sample missing each) inside that run

    def admit(self, t: float, x: float) -> int:
        """The accounting of one sample (floats): :data:`SKIP`, :data:`CONTINUE` or
        :data:`START`; counters and ``t_last`` updated (see the module docstring)."""
        dt = t - self.t_last
        if (0.0 < dt * self._fs < 1.5 and dt <= self._max_gap and abs(x) <= self.MAX_ABS_VALUE
                and not self._skipped_inside):
            # ordinary (the module docstring; NaN fails every comparison): only seen counts
            self.t_last = t
            self.samples_seen += 1
            return CONTINUE
        if not (math.isfinite(t) and abs(x) <= self.MAX_ABS_VALUE):
            self.samples_nonfinite += 1
            if t > self.t_last:          # received inside the coming step: not missing
                self._skipped_inside += 1
            return SKIP
        if t <= self.t_last:
            self.samples_out_of_order += 1
            return SKIP
        verdict = CONTINUE
        if not self._started:
            self._started = True
            verdict = START
            self.missing_in_run = self.skipped_in_run = self.holes_in_run = 0
        else:
            k = round((t - self.t_last) * self._fs)
            lost = max(k - 1 - self._skipped_inside, 0) if k > 1 else 0
            self.samples_missing += lost
            if t - self.t_last > self._max_gap:
                self.resets += 1
                verdict = START
                self.missing_in_run = self.skipped_in_run = self.holes_in_run = 0
            else:
                self.missing_in_run += lost
                self.skipped_in_run += self._skipped_inside
                self.holes_in_run += lost > 0
        self._skipped_inside = 0
        self.t_last = t
        self.samples_seen += 1
        return verdict

    def ordinary(self, dt, x):
        """Whether a sample with step ``dt`` (s) to an accepted predecessor (none skipped in
        between) and value ``x`` is admitted with nothing counted (floats or arrays)."""
        return (dt > 0.0) & (dt * self._fs < 1.5) & (dt <= self._max_gap) & (
            abs(x) <= self.MAX_ABS_VALUE)

    def admit_block(self, t: np.ndarray, x: np.ndarray):
        """:meth:`admit` over 1-D float arrays, in order; returns ``(accepted, starts)``: a
        boolean mask and the indices of the samples admitted with :data:`START`."""
        n = t.size
        tprev = np.empty(n)
        tprev[:1] = self.t_last
        tprev[1:] = t[:-1]
        with np.errstate(invalid="ignore"):
            fast = self.ordinary(t - tprev, x)
        if n and self._skipped_inside:
            fast[0] = False
        accepted = fast.copy()
        starts = []
        todo = np.flatnonzero(~fast).tolist()
        if todo:
            # element access: lists are faster where many samples need admit()
            tl, xl = (t.tolist(), x.tolist()) if 50 * len(todo) > n else (t, x)
            admit = self.admit
            done, verdicts = [], []  # the samples given to admit() and its verdicts
            i, k, m = todo[0], 1, len(todo)
            while True:
                if i > 0 and (not done or done[-1] != i - 1):  # i - 1 was ordinary
                    self.t_last = float(tl[i - 1])
                    self._skipped_inside = 0
                verdict = admit(float(tl[i]), float(xl[i]))
                done.append(i)
                verdicts.append(verdict)
                if verdict == SKIP and i + 1 < n:  # the next one's test assumed i accepted
                    i += 1
                    continue
                while k < m and todo[k] <= i:
                    k += 1
                if k == m:
                    break
                i = todo[k]
            v = np.array(verdicts)
            fast[done] = False
            accepted[done] = v != SKIP
            starts = np.array(done)[v == START].tolist()
        if n and fast[-1]:
            self.t_last = float(t[-1])
            self._skipped_inside = 0
        self.samples_seen += int(np.count_nonzero(fast))
        return accepted, starts
