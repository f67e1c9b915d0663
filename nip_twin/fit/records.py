"""Recordings → :class:`~nip_twin.fit.dataset.Dataset`: what ``nip-twin fit BAG ...`` fits.

A recording is read as the replay reads it: the project's own recordings by type
(:func:`nip_twin.bags.load_recording`: x1, x2 and the force of ``NipState``), a plant's by
topic and field (:func:`nip_twin.bags.selection.load_selection`: displacements, velocities
or accelerations of one or both rolls, the force, speed and load topics, with units). A
dataset holds one operating point: where the recording's speed or load changes, the record
is cut at the first change (and the notes say so); the thickness and hold come from the
parameters (flags), as no standard topic carries them.
"""

from __future__ import annotations

import numpy as np

from ..params import NipParameters
from .dataset import Dataset, FitError

__all__ = ["dataset_from_recording"]

_PREFIX = ("x", "v", "a")       # displacement, velocity, acceleration: quantity x1 / v1 / a1


def _cut(t_s, changes, notes, path):
    """Samples before the first operating-point change after the start; the start's values."""
    start, end = {}, None
    for t, c in sorted(changes, key=lambda e: e[0]):
        if t <= t_s[0] + 1e-9:
            start.update(c)
        elif end is None and any(start.get(k) != v for k, v in c.items()):
            end = t
    keep = np.ones(t_s.size, dtype=bool) if end is None else t_s < end
    if end is not None:
        notes.append(f"{path}: the operating point changes at t = {end:.3f} s: the record is cut there "
                     f"({int(keep.sum())} of {t_s.size} samples fitted)")
    return keep, start


def _operating_point(base: NipParameters, start: dict) -> dict:
    q = base.with_values(**start) if start else base
    return {"speed_mps": q.speed_mps, "thickness_m": q.thickness_m, "hold": q.hold,
            "nominal_force_N": q.nominal_force_N if q.hold == "load" else None,
            "nominal_penetration_m": q.nominal_penetration_m if q.hold == "penetration" else None}


def _own(path):
    from ..bags import load_recording

    rec = load_recording(path)
    notes = list(rec.problems) + list(getattr(rec, "chosen", []))
    changes = [(o.t_s, {"speed_mpm": o.speed_mps * 60.0, "thickness_mm": o.thickness_m * 1e3,
                        "hold": o.held} | ({"nominal_force_N": o.nominal_force_N} if o.held == "load" else {}))
               for o in rec.operating_points]
    if rec.t_state.size:
        t, signals = rec.t_state, {"x1": rec.x1, "x2": rec.x2, "force": rec.force_state}
    elif rec.t_force.size:
        t, signals = rec.t_force, {"force": rec.force}
    else:
        raise FitError(f"{path}: no nip signal to fit")
    return t, signals, changes, notes


def _plant(path, selection):
    from ..bags.selection import load_selection

    ps = load_selection(path, selection)
    notes = list(ps.notes) + list(ps.chosen)
    t = ps.t_s
    signals = {}
    n = ps.derivative
    by_role = {c.role: c for c in ps.channels}
    for role, k in (("x1", "1"), ("x2", "2")):
        c = by_role.get(role)
        if c is None:
            continue
        if c.t_ns.size == t.size and np.allclose((c.t_ns - ps.origin_ns) * 1e-9, t, atol=0.25 / ps.sample_rate_Hz):
            signals[_PREFIX[n] + k] = c.value
        else:
            notes.append(f"{c.ref}: not on the analysed signal's stamps: not fitted")
    if ps.force is not None:
        if ps.force_t_s.size == t.size and np.allclose(ps.force_t_s, t, atol=0.25 / ps.sample_rate_Hz):
            signals["force"] = ps.force
        elif not signals:
            t, signals = ps.force_t_s, {"force": ps.force}
        else:
            notes.append("the force is not on the displacements' stamps: not fitted (only the displacements)")
    if not signals and ps.signal == "x1_minus_x2" and n == 0:
        signals["y"] = ps.value
    return t, signals, ps.op_changes, notes


def _check_force_level(path, force, q: NipParameters, notes) -> None:
    """Under ``hold: load`` the recorded force's mean must be the operating point's static
    force N0: a load the recording does not carry (no load topic) or a unit off by 1000 would
    bias every fitted parameter without a sign (the fit then explains the offset with the
    stiffnesses). Under ``hold: penetration`` N0 follows from the contact coefficient, which
    the fit frees: the mean force then starts it (equation_error.py), and a note says so."""
    mean = float(np.mean(force))
    if q.hold == "penetration":
        notes.append(f"{path}: hold: penetration (δ0 = {q.nominal_penetration_m * 1e3:g} mm): the recorded mean force "
                     f"{mean / 1e3:.4g} kN is N0 (the parameters' {q.static_force_N / 1e3:.4g} kN); it fixes the "
                     "contact coefficient where that is free")
        return
    if not abs(mean - q.static_force_N) <= 0.05 * q.static_force_N:
        raise FitError(f"{path}: the recorded force averages {mean / 1e3:.4g} kN but the operating point's static "
                       f"force N0 is {q.static_force_N / 1e3:.4g} kN: give the load (--load TOPIC:FIELD, or "
                       f"--set nominal_force_N={mean:.6g}), or check the force's unit")


def dataset_from_recording(path, base: NipParameters, selection=None, overrides=None) -> tuple[Dataset, list[str]]:
    """The :class:`Dataset` of one recording at ``base``'s thickness and hold (its speed and
    load from the recording where it has them, unless ``overrides`` — the command line's
    ``BAG@speed_mpm=...,nominal_force_N=...`` — give them) and the notes on what was read."""
    t, signals, changes, notes = _own(path) if selection is None else _plant(path, selection)
    keep, start = _cut(np.asarray(t, dtype=float), changes, notes, path)
    start = {k: v for k, v in start.items() if k in ("speed_mpm", "nominal_force_N")}   # the rest: flags
    for k, v in (overrides or {}).items():
        if k in ("speed_mpm", "nominal_force_N"):
            if k in start and start[k] != v:
                notes.append(f"{path}: {k} = {v:g} (given after '@') replaces the recorded {start[k]:g}")
            start[k] = v
    if not changes and "speed_mpm" not in (overrides or {}):
        notes.append(f"{path}: no speed recorded: fitted at {base.speed_mps * 60:g} m/min (the parameters)")
    op = _operating_point(base, start)
    if "force" in signals:
        _check_force_level(path, np.asarray(signals["force"])[keep], base.with_values(**start) if start else base,
                           notes)
    t = np.asarray(t, dtype=float)[keep]
    data = Dataset(t - t[0], {q: np.asarray(v, dtype=float)[keep] for q, v in signals.items()},
                   name=str(path), **op)
    return data, notes
