"""Gaps in a recording's state stream, from the header stamps of its nip state topic(s).

A gap is a step between consecutive stamps longer than ``k`` times the median step (the
sample period, robust to the gaps themselves); the default ``k`` = 1.5 is the estimators'
own rule for "the next sample" (:mod:`nip_twin.estimators.accounting`: a step of
``dt · fs < 1.5`` periods is consecutive), so one missing sample is already a gap. The
samples missing in a gap are ``round(step / period) − 1`` (exact for the project's
recordings, whose stamps are ``T0 + k / fs``; an estimate for jittery plant stamps).

``nip-twin bag info`` lists them (:func:`format_gaps`); docs/RELIABILITY.md ("Two hosts")
measures them for a link that went down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..signals import stamp_ns
from .errors import BagError
from .reader import BagReader
from .schema import Decoder
from .topics import STATE_TYPE

__all__ = ["GAP_FACTOR", "Gap", "find_gaps", "state_gaps", "format_gaps"]

#: A step longer than this many median periods is a gap.
GAP_FACTOR = 1.5


@dataclass(frozen=True)
class Gap:
    """One gap: from the stamp before it to the stamp after it."""

    start_s: float          # s, stamp of the last sample before the gap, from the stream's first stamp
    end_s: float            # s, stamp of the first sample after it
    missing: int            # samples missing, round(step / period) - 1

    @property
    def duration_s(self) -> float:
        """s, the step between the two stamps (the missing time is ``missing × period``)."""
        return self.end_s - self.start_s


def find_gaps(stamps_ns, factor: float = GAP_FACTOR) -> tuple[float, list[Gap]]:
    """``(period_s, gaps)`` of a stream of stamps [ns] in arrival order: the period is the
    median step; a gap is a step > ``factor`` × period. Fewer than 3 stamps: ``(nan, [])``.
    Steps that are not forward (duplicates, stamps out of order) are not gaps and do not
    count in the period."""
    if not factor > 1.0:
        raise ValueError(f"gap factor {factor!r} is out of range: allowed > 1 (periods)")
    t = np.asarray(stamps_ns, dtype=np.int64)
    if t.size < 3:
        return float("nan"), []
    step = np.diff(t)
    fwd = step[step > 0]
    if fwd.size == 0:
        return float("nan"), []
    period_ns = float(np.median(fwd))
    origin = int(t[0])
    gaps = [Gap((int(t[i]) - origin) * 1e-9, (int(t[i + 1]) - origin) * 1e-9,
                int(round(step[i] / period_ns)) - 1)
            for i in np.flatnonzero(step > factor * period_ns)]
    return period_ns * 1e-9, gaps


def state_gaps(path, factor: float = GAP_FACTOR) -> dict[str, tuple[float, list[Gap]]]:
    """Topic -> ``(period_s, gaps)`` for every ``nip_twin_msgs/NipState`` topic of the
    recording at ``path`` (header stamps, decoded by the schemas the bag stores)."""
    reader = BagReader(path)
    topics = [n for n, ch in reader.scan().items() if ch.msgtype == STATE_TYPE]
    dec = Decoder(path, reader.channels)
    for n in topics:
        dec.check(n)
    stamps: dict[str, list[int]] = {n: [] for n in topics}
    for m in reader.iter_messages(topics):
        stamps[m.topic].append(stamp_ns(dec.decode(m).header.stamp))
    return {n: find_gaps(s, factor) for n, s in stamps.items()}


def format_gaps(path, factor: float = GAP_FACTOR) -> list[str]:
    """The lines ``nip-twin bag info`` prints: one per gap, or one saying there is none."""
    try:
        found = state_gaps(path, factor)
    except BagError as exc:          # bag info still lists what it can read
        return [f"gaps: not checked: {exc}"]
    out = []
    for topic, (period_s, gaps) in sorted(found.items()):
        if not gaps:
            if period_s == period_s:     # not NaN: enough samples to tell
                out.append(f"gaps: none in {topic} (no step > {factor:g} x the median period "
                           f"{period_s * 1e3:.6g} ms)")
            continue
        lost = sum(g.missing for g in gaps)
        out.append(f"gaps: {len(gaps)} in {topic} (step > {factor:g} x the median period "
                   f"{period_s * 1e3:.6g} ms), {lost} samples missing:")
        out += [f"  gap {g.start_s:.6f} s .. {g.end_s:.6f} s from the first stamp: {g.duration_s:.6f} s, "
                f"{g.missing} samples missing" for g in gaps]
    return out
