"""A topic's numeric fields as arrays, and what they look like: range, spread, and how much
of their variance lies in the nip-mode band (``nip-twin inspect``, and the messages of the
plant selection that list the fields that do vary).

Band share: the field is resampled on a uniform grid at its measured rate (``np.interp``
on its stamps; at most the last :data:`BAND_WINDOW` samples), its mean removed, and the share
of its power spectrum (``numpy.fft.rfft``, Hann window) at band_lo ≤ f ≤ band_hi among all
f > 0. ``None`` where the rate cannot show the band (Nyquist ≤ band_lo) or the field is constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..signals import FieldPath, has_stamp, numeric_fields, stamp_ns
from .errors import BagError

__all__ = ["BAND_HZ", "BAND_WINDOW", "OSCILLATES_SHARE", "TopicArrays", "collect", "read_topic", "band_share",
           "field_stats", "varying_fields"]

#: The nip-mode band [Hz] (the estimators' default band).
BAND_HZ = (20.0, 300.0)
#: Most samples of a field that the band share looks at (its last ones).
BAND_WINDOW = 1 << 16
#: A field oscillates in the band when this share of its variance lies in the band.
OSCILLATES_SHARE = 0.5


@dataclass
class TopicArrays:
    """Every numeric field of one topic as arrays: ``fields`` maps a path (``vector.x``; a
    numeric sequence as ``name[0..n-1]``, values of all elements) to its values;
    ``t_ns``: header stamps where the first message has a non-zero one, else log times;
    ``time_source``: ``"header"`` or ``"log"``."""

    topic: str
    msgtype: str
    count: int
    t_ns: np.ndarray
    log_ns: np.ndarray
    time_source: str
    fields: dict

    def rate_Hz(self) -> float:
        """1 / median positive step of ``t_ns`` (NaN with fewer than two distinct stamps)."""
        d = np.diff(np.sort(self.t_ns))
        d = d[d > 0]
        return float(1e9 / np.median(d)) if d.size else math.nan


def collect(reader, topics=None, types=()) -> dict:
    """The raw messages of ``topics`` (None: all) and of any topic of the message ``types``
    in one pass over the recording (topic -> list); the reader's channels are then known."""
    out = {t: [] for t in topics or ()}
    types = set(types)
    for m in reader.iter_messages():
        if topics is None or m.topic in out or m.msgtype in types:
            out.setdefault(m.topic, []).append(m)
    return out


def read_topic(reader, decoder, topic: str, limit: Optional[int] = None, messages=None) -> TopicArrays:
    """Decode ``topic`` of an open :class:`~nip_twin.bags.BagReader` (channels scanned) and
    gather its numeric fields; ``limit``: at most this many messages (the first ones);
    ``messages``: its raw messages (:func:`collect`), else read from ``reader``."""
    ch = decoder.check(topic)
    raw_t, log_t, rows, paths, getters = [], [], [], None, None
    stamped = None
    for m in (reader.iter_messages([topic]) if messages is None else messages):
        msg = decoder.decode(m)
        if paths is None:
            paths = [p for p in numeric_fields(msg) if not p.startswith("header.stamp.")]
            getters = [FieldPath(p.split("[0..")[0]) for p in paths]
            stamped = has_stamp(msg)
        row = []
        for g in getters:
            try:
                row.append(g(msg))
            except (AttributeError, IndexError, TypeError):
                row.append(math.nan)
        rows.append(row)
        log_t.append(m.log_time_ns)
        raw_t.append(stamp_ns(msg.header.stamp) if stamped else m.log_time_ns)
        if limit is not None and len(rows) >= limit:
            break
    fields = {}
    for j, p in enumerate(paths or []):
        if p.endswith("]"):
            try:
                fields[p] = np.concatenate([np.asarray(r[j], dtype=float).ravel() for r in rows])
            except (TypeError, ValueError):
                continue
        else:
            fields[p] = np.array([r[j] for r in rows], dtype=float)
    return TopicArrays(topic, ch.msgtype, len(rows), np.asarray(raw_t, dtype=np.int64),
                       np.asarray(log_t, dtype=np.int64), "header" if stamped else "log", fields)


def band_share(t_ns: np.ndarray, v: np.ndarray, band_Hz=BAND_HZ) -> Optional[float]:
    """Share of the variance of ``v`` (stamps ``t_ns``) in ``band_Hz`` (module docstring)."""
    ok = np.isfinite(v)
    t, v = t_ns[ok], v[ok]
    if v.size < 16 or np.ptp(v) == 0:
        return None
    order = np.argsort(t, kind="stable")
    t, v = (t[order] - t[order][0]) * 1e-9, v[order]
    d = np.diff(t)
    d = d[d > 0]
    if not d.size:
        return None
    fs = 1.0 / float(np.median(d))
    if fs / 2 <= band_Hz[0]:
        return None
    grid = np.arange(0.0, t[-1], 1.0 / fs)[-BAND_WINDOW:]
    if grid.size < 16:
        return None
    # a step that repeats a stamp keeps the last value (np.interp needs increasing x)
    keep = np.r_[np.diff(t) > 0, True]
    u = np.interp(grid, t[keep], v[keep])
    u = (u - u.mean()) * np.hanning(u.size)
    p = np.abs(np.fft.rfft(u)) ** 2
    f = np.fft.rfftfreq(u.size, 1.0 / fs)
    total = float(p[1:].sum())
    if total <= 0:
        return None
    return float(p[(f >= band_Hz[0]) & (f <= band_Hz[1])].sum() / total)


def field_stats(arrays: TopicArrays, band_Hz=BAND_HZ) -> dict:
    """Per field: min, max, mean, std (of the finite values), the count of non-finite values,
    the band share (None for sequences and where it cannot be told) and ``oscillates``."""
    out = {}
    for p, v in arrays.fields.items():
        fin = v[np.isfinite(v)]
        share = None if p.endswith("]") or v.size != arrays.t_ns.size else band_share(arrays.t_ns, v, band_Hz)
        out[p] = {"min": float(fin.min()) if fin.size else None, "max": float(fin.max()) if fin.size else None,
                  "mean": float(fin.mean()) if fin.size else None, "std": float(fin.std()) if fin.size else None,
                  "non_finite": int(v.size - fin.size), "band_share": share,
                  "oscillates": bool(share is not None and share >= OSCILLATES_SHARE)}
    return out


def varying_fields(reader, decoder, topic: str, limit: int = 20000) -> list[str]:
    """Numeric fields of ``topic`` that are not constant (over its first ``limit`` messages),
    for messages that name the fields a user could have meant."""
    try:
        arr = read_topic(reader, decoder, topic, limit)
    except BagError:
        return []
    return [p for p, v in arr.fields.items() if np.isfinite(v).any() and np.nanmax(v) > np.nanmin(v)]
