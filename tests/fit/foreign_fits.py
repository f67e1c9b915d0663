"""Fits of foreign random rigs (tests/foreign: jitcdde truth, noise on every signal, records
that begin mid-vibration, a growing and a decaying operating point per rig) from the
packaged defaults, read through the plant selection as ``nip-twin fit`` reads them."""

from __future__ import annotations

import numpy as np

from nip_twin.analysis.stability import assess
from nip_twin.bags.selection import Selection
from nip_twin.fit import fit
from nip_twin.fit.records import dataset_from_recording
from nip_twin.params import NipParameters

KINDS = ("growing", "decaying")


def rig_seeds(n: int, first: int = 0) -> list[int]:
    """The first n rig seeds from ``first`` that have both a growing and a decaying point
    (about half of the rigs have no growing point in 440–560 m/min at any cover)."""
    from tests.foreign.rigs import operating_point

    out, s = [], first
    while len(out) < n:
        try:
            for kind in KINDS:
                operating_point(s, kind)
            out.append(s)
        except LookupError:
            pass
        s += 1
    return out


def selection(seed: int) -> Selection:
    pm = f"/pm{1 + seed % 4}/calender/nip{1 + seed % 2}"       # tests/foreign/rigs.py mill_layout
    return Selection(x1=f"{pm}/probes:vector.y", x2=f"{pm}/probes:vector.z", unit="um",
                     force=f"{pm}/load_cell:wrench.force.x", force_unit="kN", speed=f"{pm}/line_speed:data",
                     speed_unit="m/min", load=f"{pm}/nip_load:data", load_unit="kN")


def rig_datasets(foreign_record, seed: int):
    """(truth per record, datasets) of rig ``seed``."""
    truths, datasets = [], []
    base = NipParameters.default()
    for kind in KINDS:
        rec = foreign_record(kind=kind, seed=seed)
        d, _ = dataset_from_recording(rec.path, base.with_values(thickness_mm=rec.params.thickness_m * 1e3),
                                      selection(seed))
        truths.append(rec.params)
        datasets.append(d)
    return truths, datasets


def fit_rig(foreign_record, seed: int) -> dict:
    """The fit of rig ``seed`` and what the tests check: residual / noise per signal, each
    determined parameter's interval against the truth, the stability at each record's point."""
    truths, datasets = rig_datasets(foreign_record, seed)
    r = fit(datasets, NipParameters.default(), undetermined="warn")
    noise = {"x1": 2e-7, "x2": 2e-7, "force": 50.0}
    ratios = [rms[q] / noise[q] for rms in r.residual_rms for q in rms]
    iv = r.intervals()
    pairs = [(n, iv[n][0] <= getattr(truths[0], n) <= iv[n][1]) for n in r.free
             if r.verdicts[n].status == "determined"]
    stab = []
    for k, t in enumerate(truths):
        a, b = assess(t), assess(r.operating_points[k])
        stab.append((a.critical_thickness_m, b.critical_thickness_m, a.chatter_frequency_Hz, b.chatter_frequency_Hz))
    return {"seed": seed, "result": r, "ratios": ratios, "pairs": pairs, "stability": stab,
            "datasets": datasets, "truths": truths}


def flipped_x2(d):
    """The dataset with x2 recorded with the wrong sign."""
    from nip_twin.fit import Dataset

    sig = dict(d.signals)
    sig["x2"] = -sig["x2"]
    return Dataset(d.t_s, sig, speed_mps=d.speed_mps, thickness_m=d.thickness_m, hold=d.hold,
                   nominal_force_N=d.nominal_force_N, nominal_penetration_m=d.nominal_penetration_m, name=d.name)


def coverage_table(fits) -> dict:
    inside = [ok for f in fits for _, ok in f["pairs"]]
    return {"rigs": len(fits), "determined_pairs": len(inside), "inside": int(np.sum(inside))}
