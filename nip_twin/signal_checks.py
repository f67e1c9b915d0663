"""Checks of a plant signal: never a silent wrong number (issue 13, item 4). No ROS import.

A plant records its nip under its own topics, fields and units; a selection that does not
fit gives numbers that look fine and are wrong. :class:`StreamChecks` watches one selected
stream (``name`` = ``TOPIC:FIELD``) sample by sample (or block by block) and says, naming
the stream, what is wrong with the samples of the last window (at least ``window_s`` of
stamps):

=====================  ===============================================================
problem                when
=====================  ===============================================================
constant / zero        every finite value of the window is the same (0: "zero")
non-finite             NaN or ±inf values
duplicated stamps      a stamp equal to the previous one
stamps out of order    a stamp below the previous one
rate                   the rate of the stamps, (n − 1 + lost) / span, differs from the
                       configured one by more than ``rate_tolerance`` (relative)
lost in transport      samples never received: a step of k = round(dt·fs) > 1 periods
                       counts k − 1 (a queue overflow, a gap in the stamps); named as a
                       loss, never as a wrong rate of the stamps
magnitude              the peak-to-peak value [SI] is implausible for the quantity in
                       the stated unit (:data:`PLAUSIBLE_PEAK_TO_PEAK`): a displacement
                       of centimetres ("is the unit mm or um?"), or a mean force far
                       from the nominal load (:func:`force_unit_problem`)
=====================  ===============================================================

A missing field is found by :class:`nip_twin.signals.FieldPath` at the first message (its
error lists the numeric fields the message does have). The operating-point inputs (speed,
load) are checked value by value: :func:`speed_unit_problem`, :func:`force_unit_problem`.
Two displacement (or acceleration) sensors that move in phase, where the nip mode is
antiphase, are named by :func:`phase_problem` (:func:`phase_correlation`): the selection
with x2 negated (``TOPIC:-FIELD``) is suggested.

One set of thresholds, one check per problem (issue 20, item 5): the monitor node (live, per
window, :class:`StreamChecks`) and the recording loader :mod:`nip_twin.bags.selection`
(offline, on the whole record, :func:`nip_twin.bags.selection.check_channel`) call the same
functions below with the same constants (:data:`RATE_TOLERANCE`, :data:`MAX_NON_FINITE`,
:data:`PLAUSIBLE_PEAK_TO_PEAK`), so the same samples get the same verdict and the same text
(after the stream's name; offline a refusal may add where the first bad message is). Texts
are one line each. Live every problem is a WARN in the status; offline a problem refuses the
record, except a transport loss and fewer than :data:`MAX_NON_FINITE` non-finite values,
which are a note (the values are dropped) — as live, where those are counted and skipped.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from .params import SPECS

__all__ = ["RATE_TOLERANCE", "MAX_NON_FINITE", "PLAUSIBLE_PEAK_TO_PEAK", "stamp_counts", "lost_and_holes",
           "regular_holes", "non_finite_problem", "stamp_problems", "rate_problem", "loss_problem", "constant_problem",
           "value_problems", "quantity_of_unit", "StreamChecks", "magnitude_problem",
           "speed_unit_problem", "load_unit_problem", "force_unit_problem", "mean_force_problem",
           "gravity_unit_problem", "PLAUSIBLE_LOAD_N", "IN_PHASE_CORRELATION",
           "phase_correlation", "phase_problem"]

#: Largest relative difference of the stamps' rate, (n − 1 + lost) / span, from the configured
#: sample rate. A rate error is a frequency error of the same share (2 % of an 82 Hz nip mode:
#: 1.6 Hz), so it must be small; the statistic resolves it in a 1 s window (one sample of
#: 1/(fs · 1 s) ≤ 0.1 % at fs ≥ 1 kHz, and the span is stamp to stamp, so jitter of the
#: stamps between the window's ends does not enter) as on a whole record.
RATE_TOLERANCE = 0.02
#: Largest share of non-finite values (NaN/inf) that is skipped (live) or dropped with a note
#: (offline) rather than named as a problem (live) or refused (offline).
MAX_NON_FINITE = 0.01

#: SI dimension -> (smallest, largest) plausible peak-to-peak of a nip vibration signal. A
#: roll displacement of a calender vibrates by nm to hundreds of µm; a vibration of mm is
#: already destructive, so centimetres mean a unit mix-up. The lower bound catches values
#: in m declared as µm (1e-6 too small).
PLAUSIBLE_PEAK_TO_PEAK = {"m": (1e-11, 2e-3), "m/s": (1e-9, 5.0), "m/s^2": (1e-7, 2000.0),
                          "N": (1e-3, 1e7)}
#: Where a value too large or too small in a unit most likely comes from.
_UNIT_HINTS = {("m", "large"): "is the unit mm or um?", ("mm", "large"): "is the unit um?",
               ("um", "small"): "is the unit m or mm?", ("µm", "small"): "is the unit m or mm?",
               ("mm", "small"): "is the unit m?", ("m/s^2", "large"): "is the unit mm/s^2?",
               ("g", "large"): "is the unit m/s^2 or mm/s^2?", ("kN", "large"): "is the unit N?",
               ("N", "small"): "is the unit kN?", ("m/s", "large"): "is the unit mm/s?",
               ("mm/s", "small"): "is the unit m/s?"}


def quantity_of_unit(unit: str) -> str:
    """The SI dimension of ``unit`` (m, m/s, m/s^2, N), from :data:`nip_twin.signals.UNIT_SCALE`."""
    from .signals import UNIT_SCALE

    return UNIT_SCALE[unit][1]


def _fmt(v: float, si: str) -> str:
    if si == "m":
        return f"{v * 1e6:.4g} µm" if abs(v) < 1e-3 else f"{v * 1e3:.4g} mm"
    return f"{v:.4g} {si}"


def stamp_counts(t_s, t_prev: float = -math.inf) -> tuple[int, int]:
    """(duplicated, out of order) stamps of ``t_s`` [s] in arrival order: a stamp equal to the
    largest one before it, or below it (``t_prev``: the largest before ``t_s[0]``); NaN
    stamps count in neither."""
    t = np.asarray(t_s, dtype=float).ravel()
    if t.size == 0:
        return 0, 0
    ok = ~np.isnan(t)
    before = np.maximum.accumulate(np.concatenate([[t_prev], np.where(ok, t, -math.inf)]))[:-1]
    return int(np.count_nonzero(ok & (t == before))), int(np.count_nonzero(ok & (t < before)))


def lost_and_holes(steps_s, sample_rate_Hz: float) -> tuple[int, int]:
    """(samples missing, steps that miss samples: the holes) in the steps ``steps_s`` [s] of
    increasing stamps: a step of k = round(dt·fs) > 1 periods (longer than 1.5 periods) is a
    hole and counts k − 1 missing."""
    steps = np.asarray(steps_s, dtype=float).ravel()
    gaps = steps[steps > 1.5 / sample_rate_Hz] if sample_rate_Hz > 0 else steps[:0]
    return (int(np.sum(np.rint(gaps * sample_rate_Hz))) - gaps.size if gaps.size else 0), int(gaps.size)


def regular_holes(received: int, lost: int, holes: int) -> bool:
    """More than a third of the samples missing, in holes at a third of the ``received``
    steps or more: stamps at another rate (they leave a hole at every step), not a transport
    loss (a burst overflowing a queue loses many samples in few holes). The monitor's rule
    too (:mod:`nip_twin.monitor`)."""
    return 2 * lost > received and 3 * holes >= received


def non_finite_problem(name: str, n_bad: int, n: int) -> str:
    """"" unless more than :data:`MAX_NON_FINITE` of ``n`` values are NaN/inf (fewer are
    skipped live and dropped offline, each said elsewhere), else the count."""
    if n <= 0 or n_bad <= MAX_NON_FINITE * n:
        return ""
    return f"{name}: {n_bad} non-finite values (NaN/inf) of {n}, more than {MAX_NON_FINITE:.0%}"


def stamp_problems(name: str, duplicated: int, out_of_order: int) -> list[str]:
    """One text per kind of bad stamp (:func:`stamp_counts`); empty when there is none."""
    out = []
    if duplicated:
        out.append(f"{name}: {duplicated} duplicated stamps (a stamp equal to the previous one)")
    if out_of_order:
        out.append(f"{name}: {out_of_order} stamps out of order (below the previous one)")
    return out


def _rate(received: int, lost: int, span_s: float) -> float:
    return (received + lost) / span_s


def rate_problem(name: str, received: int, lost: int, holes: int, span_s: float, sample_rate_Hz: float,
                 tolerance: float = RATE_TOLERANCE) -> str:
    """"" unless the stamps' rate (``received`` steps + ``lost`` samples) / ``span_s`` [s]
    differs from ``sample_rate_Hz`` by more than ``tolerance`` (relative), or the samples
    are lost in :func:`regular_holes` (``holes``: the steps that miss samples): most likely
    stamps at another rate.

    The same statistic on a 1 s window (live) and on the whole record (offline, the span
    from the first to the last stamp): counting the lost samples in the gaps makes it the
    rate of the stamps, not of the received samples, on any span, so one threshold serves
    both (:data:`RATE_TOLERANCE`)."""
    if not (sample_rate_Hz > 0 and received >= 1 and span_s > 0):
        return ""
    if abs(_rate(received, lost, span_s) / sample_rate_Hz - 1.0) <= tolerance and not regular_holes(
            received, lost, holes):
        return ""
    return (f"{name}: measured rate {received / span_s:.4g} Hz from the stamps, configured "
            f"sample_rate_Hz {sample_rate_Hz:g} Hz")


def loss_problem(name: str, received: int, lost: int, holes: int, span_s: float, sample_rate_Hz: float,
                 tolerance: float = RATE_TOLERANCE) -> str:
    """"" unless samples were lost in transport while the stamps' rate is right
    (:func:`rate_problem` is then ""): named as a loss, never as a wrong rate."""
    if not lost or rate_problem(name, received, lost, holes, span_s, sample_rate_Hz, tolerance):
        return ""
    return (f"{name}: {lost} of {received + lost} samples lost in transport "
            f"(gaps in the stamps, e.g. a queue overflow; the stamps' rate is right)")


def constant_problem(name: str, n: int, value: float, si: str) -> str:
    """The text for ``n`` finite samples all equal to ``value`` [SI, dimension ``si``]."""
    if value == 0.0:
        return f"{name}: zero over {n} samples (sensor not connected or wrong field?)"
    return f"{name}: constant at {_fmt(value, si)} over {n} samples (sensor stuck or wrong field?)"


def value_problems(name: str, peak_to_peak: float, mean: float, unit: str,
                   expected_mean: Optional[float] = None, force_mean: bool = True) -> list[str]:
    """The magnitude checks of a varying signal [SI] read in ``unit``: its peak-to-peak
    value (:func:`magnitude_problem`); a force's mean against ``expected_mean`` [N]
    (:func:`force_unit_problem`) or, without one, as a nip's load (:func:`mean_force_problem`;
    ``force_mean=False``: not here, the caller compares it with a load it reads later);
    an acceleration's mean against gravity (:func:`gravity_unit_problem`)."""
    si = quantity_of_unit(unit)
    texts = [magnitude_problem(name, peak_to_peak, unit)]
    if si == "N" and force_mean:
        texts.append(force_unit_problem(name, mean, unit, expected_mean)
                     if expected_mean else mean_force_problem(name, mean, unit))
    elif si == "m/s^2":
        texts.append(gravity_unit_problem(name, mean, unit))
    return [t for t in texts if t]


class StreamChecks:
    """Per-window checks of one stream (module docstring). ``unit``: the stated unit of the
    raw values (the checks take SI values; the unit names the hints); ``sample_rate_Hz``: the
    configured rate (0: not checked); ``window_s``: least span of stamps per verdict.

    ``add(t, v)`` / ``add_block(t, v)`` per sample or block (t [s], v [SI]); ``problems()``:
    the verdicts of the last complete window (a list of one-line texts, empty when fine);
    ``expected_mean``: a force's nominal value [N] (the mean is then compared)."""

    def __init__(self, name: str, unit: str, sample_rate_Hz: float = 0.0, rate_tolerance: float = RATE_TOLERANCE,
                 window_s: float = 1.0):
        self.name = name
        self.unit = unit
        self.si = quantity_of_unit(unit)
        self.fs = float(sample_rate_Hz)
        self.rate_tolerance = float(rate_tolerance)
        self.window_s = float(window_s)
        self._gap_step = 1.5 / self.fs if self.fs > 0 else math.inf  # a longer step lost samples
        self.expected_mean: Optional[float] = None
        self._verdict: list[str] = []
        self.windows = 0
        self._t_prev = -math.inf
        self._clear()

    def _clear(self) -> None:
        self._n = 0              # samples with a finite stamp (any value)
        self._nonfinite = 0
        self._dup = 0
        self._ooo = 0
        self._t_first = math.nan
        self._n_rate = 0         # in-order stamps since _t_first
        self._lost = 0           # samples missing in the gaps of those stamps
        self._holes = 0          # the steps that miss samples (regular_holes)
        self._vmin = math.inf
        self._vmax = -math.inf
        self._sum = 0.0
        self._n_fin = 0

    # ---------------------------------------------------------------- input
    def add(self, t: float, v: float) -> None:
        """One sample: stamp ``t`` [s], SI value ``v``."""
        self._n += 1
        if v - v != 0.0:                       # NaN or inf
            self._nonfinite += 1
        else:
            self._n_fin += 1
            self._sum += v
            if v < self._vmin:
                self._vmin = v
            if v > self._vmax:
                self._vmax = v
        tp = self._t_prev
        if t > tp:
            self._t_prev = t
            if self._t_first != self._t_first:  # NaN: the window's first stamp
                self._t_first = t
                self._n_rate = 1
            else:
                self._n_rate += 1
                if t - tp > self._gap_step:
                    self._lost += round((t - tp) * self.fs) - 1
                    self._holes += 1
                if t - self._t_first >= self.window_s:
                    self._close(t)
        elif t == tp:
            self._dup += 1
        elif t == t:
            self._ooo += 1

    def add_block(self, t, v) -> None:
        """Many samples (arrays, in order)."""
        t = np.asarray(t, dtype=float).ravel()
        v = np.asarray(v, dtype=float).ravel()
        if t.size == 0:
            return
        fin = np.isfinite(v)
        tp = np.concatenate([[self._t_prev], t[:-1]])
        steps = t - tp
        if not (np.all(steps > 0) and self._t_first == self._t_first
                and t[-1] - self._t_first < self.window_s):
            for ti, vi in zip(t.tolist(), v.tolist()):   # window closes or stamps are irregular
                self.add(ti, vi)
            return
        self._n += t.size
        self._nonfinite += int(t.size - np.count_nonzero(fin))
        if fin.any():
            vf = v[fin]
            self._n_fin += vf.size
            self._sum += float(vf.sum())
            self._vmin = min(self._vmin, float(vf.min()))
            self._vmax = max(self._vmax, float(vf.max()))
        self._n_rate += t.size
        lost, holes = lost_and_holes(steps, self.fs)
        self._lost += lost
        self._holes += holes
        self._t_prev = float(t[-1])

    # ---------------------------------------------------------------- verdicts
    def _close(self, t_last: float) -> None:
        name = self.name
        out = [non_finite_problem(name, self._nonfinite, self._n)]
        out += stamp_problems(name, self._dup, self._ooo)
        got, span = self._n_rate - 1, t_last - self._t_first
        lost = max(self._lost - self._ooo, 0)    # a sample late out of order filled a hole
        if self.fs > 0:
            out += [rate_problem(name, got, lost, self._holes, span, self.fs, self.rate_tolerance),
                    loss_problem(name, got, lost, self._holes, span, self.fs, self.rate_tolerance)]
        if self._n_fin:
            p2p = self._vmax - self._vmin
            mean = self._sum / self._n_fin
            out += ([constant_problem(name, self._n_fin, mean, self.si)] if p2p == 0.0 else
                    value_problems(name, p2p, mean, self.unit, self.expected_mean))
        self._verdict = [t for t in out if t]
        self.windows += 1
        self._clear()
        self._t_first = t_last
        self._n_rate = 1

    def problems(self) -> list[str]:
        """The verdicts of the last complete window (empty: none yet, or all fine)."""
        return list(self._verdict)


def magnitude_problem(name: str, peak_to_peak: float, unit: str) -> str:
    """"" if a signal's peak-to-peak value [SI] (read from ``name`` in ``unit``) is plausible
    for a nip vibration (:data:`PLAUSIBLE_PEAK_TO_PEAK`), else why not, with the likely unit."""
    si = quantity_of_unit(unit)
    lo, hi = PLAUSIBLE_PEAK_TO_PEAK[si]
    if lo <= peak_to_peak <= hi:
        return ""
    side = "large" if peak_to_peak > hi else "small"
    hint = _UNIT_HINTS.get((unit, side), "is the unit right?")
    return (f"{name}: peak-to-peak {_fmt(peak_to_peak, si)} is implausibly {side} for a nip vibration in "
            f"{unit} (plausible {_fmt(lo, si)} .. {_fmt(hi, si)}): {hint}")


#: Plausible nominal load of a calender nip [N]: line loads of 5-400 kN/m over 0.1-10 m of
#: roll face (the default nip: 60 kN). A load in kN read as N (45 N for 45 kN) falls below.
PLAUSIBLE_LOAD_N = (500.0, 2.0e7)


def load_unit_problem(name: str, load_N: float, unit: str) -> str:
    """"" if a nominal load [N] (read from ``name`` in ``unit``) is plausible for a calender
    nip (:data:`PLAUSIBLE_LOAD_N`, inside the nip parameters' range of ``nominal_force_N``),
    else why not, with the likely unit."""
    spec = next(s for s in SPECS if s.name == "nominal_force_N")
    if not math.isfinite(load_N):
        return f"{name}: load {load_N!r} is not finite"
    lo, hi = max(spec.low, PLAUSIBLE_LOAD_N[0]), min(spec.high, PLAUSIBLE_LOAD_N[1])
    if lo <= load_N <= hi:
        return ""
    hint = {"N": "is the unit kN?", "kN": "is the unit N?"}.get(unit, "is the unit right?")
    return (f"{name}: load {load_N:.4g} N (read as {unit}) is outside a calender nip's {lo:g} .. "
            f"{hi:g} N: {hint}")


def mean_force_problem(name: str, force_N: float, unit: str) -> str:
    """A force's mean [N] without a load to compare it with: the static nip force is the
    nominal load, so it must be plausible as one (:func:`load_unit_problem`); "" if so."""
    text = load_unit_problem(name, force_N, unit)
    return text.replace(": load ", ": mean force ", 1) if text else ""


def gravity_unit_problem(name: str, mean_SI: float, unit: str) -> str:
    """An accelerometer's mean [m/s²] read in ``unit``: an axis that carries gravity reads
    G0 = 9.80665 m/s². Read in m/s², a mean of 1.00 (±5 %) is gravity in g and one of
    1000 G0 gravity in mm/s²; read in g, a mean of G0² m/s² (≈ 96.2) is m/s² read as g.
    "" otherwise (an axis without gravity cannot tell g from m/s² by its mean)."""
    from .signals import G0

    slips = {"m/s^2": ((1.0, "is the unit g?"), (1000.0 * G0, "is the unit mm/s^2?")),
             "g": ((G0 * G0, "is the unit m/s^2?"),)}.get(unit, ())
    m = abs(mean_SI)
    for value, hint in slips:
        if abs(m / value - 1.0) <= 0.05:
            return (f"{name}: mean acceleration {mean_SI:.4g} m/s^2 (read as {unit}) is gravity "
                    f"({G0:g} m/s^2) in another unit: {hint}")
    return ""


def speed_unit_problem(name: str, speed_mps: float, unit: str) -> str:
    """"" if ``speed_mps`` [m/s] (read from ``name`` in ``unit``) lies in the nip parameters'
    speed range, else why not, with the likely unit."""
    spec = next(s for s in SPECS if s.name == "speed_mpm")
    lo, hi = spec.low / 60.0, spec.high / 60.0
    if not math.isfinite(speed_mps):
        return f"{name}: speed {speed_mps!r} is not finite"
    if lo <= speed_mps <= hi:
        return ""
    hint = {"m/s": "is the unit m/min?", "m/min": "is the unit m/s?"}.get(unit, "is the unit right?")
    return (f"{name}: speed {speed_mps * 60.0:.4g} m/min (read as {unit}) is outside the nip's "
            f"{spec.low:g} .. {spec.high:g} m/min: {hint}")


def force_unit_problem(name: str, force_N: float, unit: str, nominal_N: float) -> str:
    """"" if a mean force ``force_N`` [N] is within a factor 20 of ``nominal_N`` [N], else
    why not (a factor 1000 away: N and kN mixed up)."""
    if not (math.isfinite(force_N) and nominal_N > 0):
        return "" if math.isfinite(force_N) else f"{name}: force {force_N!r} is not finite"
    r = abs(force_N) / nominal_N
    if 1.0 / 20.0 <= r <= 20.0:
        return ""
    hint = {"N": "is the unit kN?", "kN": "is the unit N?"}.get(unit, "is the unit right?") \
        if (r > 200 or r < 1 / 200) else "is the unit or the field right?"
    return (f"{name}: mean force {force_N:.4g} N (read as {unit}) is {r:.3g} x the nominal load "
            f"{nominal_N:.4g} N: {hint}")


#: Correlation of x1 and x2 above which the two move in phase (the nip mode moves the rolls
#: against each other, so x1 − x2 would cancel it: a sensor mounted the other way round).
IN_PHASE_CORRELATION = 0.5


def phase_correlation(t1_s, v1, t2_s, v2) -> float:
    """Correlation coefficient of two signals over their common span (``v2`` interpolated at
    the stamps ``t1_s`` [s]; means removed); NaN if it cannot be told."""
    t1, v1 = np.asarray(t1_s, dtype=float), np.asarray(v1, dtype=float)
    t2, v2 = np.asarray(t2_s, dtype=float), np.asarray(v2, dtype=float)
    o1, o2 = np.argsort(t1, kind="stable"), np.argsort(t2, kind="stable")
    t1, v1, t2, v2 = t1[o1], v1[o1], t2[o2], v2[o2]
    keep = (t1 >= t2[0]) & (t1 <= t2[-1]) & np.isfinite(v1) if t2.size else np.zeros(t1.size, bool)
    if keep.sum() < 16:
        return math.nan
    a = v1[keep] - v1[keep].mean()
    ok2 = np.isfinite(v2)
    b = np.interp(t1[keep], t2[ok2], v2[ok2])
    b = b - b.mean()
    den = math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
    return float(np.dot(a, b) / den) if den > 0 else math.nan


def phase_problem(x1_name: str, x2_name: str, correlation: float) -> str:
    """"" unless x1 and x2 move in phase (``correlation`` > :data:`IN_PHASE_CORRELATION`);
    then why that is suspect and the selection that flips x2 (``TOPIC:-FIELD``)."""
    if not correlation > IN_PHASE_CORRELATION:
        return ""
    topic, _, field = x2_name.partition(":")
    flipped = f"{topic}:{field[1:] if field.startswith('-') else '-' + field}"
    return (f"x1 {x1_name} and x2 {x2_name} move in phase (correlation {correlation:+.2f}) where the nip "
            f"mode moves the rolls against each other: x1 - x2 cancels it; if roll 2's sensor is mounted "
            f"the other way round, select it as {flipped}")
