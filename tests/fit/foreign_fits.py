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
#: The first ten rig seeds with a growing and a decaying point (``rig_seeds(10)``, which scans
#: every seed's speeds and covers: ≈ 1 min of CPU; test_foreign_rigs checks it in the slow tier).
TEN_RIGS = (1, 3, 4, 8, 11, 14, 17, 20, 21, 27)


def has_both_points(seed: int) -> bool:
    """Whether rig ``seed`` has a growing and a decaying point (tests/foreign/rigs.py)."""
    from tests.foreign.rigs import operating_point

    try:
        for kind in KINDS:
            operating_point(seed, kind)
    except LookupError:
        return False
    return True


def rig_seeds_parallel(n: int, first: int = 0, workers: int = 2) -> list[int]:
    """:func:`rig_seeds` with the seeds' scans (≈ 1-8 s of CPU each) in worker processes."""
    import multiprocessing
    import sys
    from concurrent.futures import ProcessPoolExecutor

    out, start = [], first
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_set_path, initargs=(list(sys.path),)) as ex:
        while len(out) < n:
            chunk = list(range(start, start + 2 * (n - len(out)) + 4))
            out += [s for s, ok in zip(chunk, ex.map(has_both_points, chunk)) if ok]
            start = chunk[-1] + 1
    return out[:n]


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


def rig_datasets_direct(module, seed: int):
    """(truth per record, datasets) of rig ``seed`` from jitcdde's arrays with their noise,
    as the plant selection would read them (SI; speed, load and cover from the rig), without
    the rosbags round trip (tests/foreign/rigs.foreign_arrays)."""
    from nip_twin.fit import Dataset
    from tests.foreign import rigs

    truths, datasets = [], []
    for kind in KINDS:
        p, t, sig = rigs.foreign_arrays(module, kind, seed)
        truths.append(p)
        datasets.append(Dataset(t, sig, speed_mps=p.speed_mps, thickness_m=p.thickness_m,
                                nominal_force_N=p.nominal_force_N, name=f"rig {seed} {kind}"))
    return truths, datasets


def fit_rig(foreign_record, seed: int, direct=None) -> dict:
    """The fit of rig ``seed`` and what the tests check: residual / noise per signal, each
    determined parameter's interval against the truth, the stability at each record's point.
    ``direct``: the compiled jitcdde module, to fit the arrays without the rosbags round trip
    (``foreign_record`` is then not used)."""
    truths, datasets = rig_datasets(foreign_record, seed) if direct is None else rig_datasets_direct(direct, seed)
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


def fit_rig_in_process(seed: int, module: str, records) -> dict:
    """:func:`fit_rig` in a worker process: the rig's records made by jitcdde with the
    compiled ``module`` in the directory ``records`` (or read back from there); ``records``
    None: the arrays without the rosbags round trip."""
    from pathlib import Path

    from tests.foreign import rigs

    if records is None:
        return fit_rig(None, seed, direct=Path(module))

    def record(kind="growing", seed=0, duration_s=None):
        return rigs.make_record(Path(module), Path(records), kind, seed, duration_s)

    return fit_rig(record, seed)


def fit_rigs(seeds, module, records, workers: int = 2, bagged=None) -> list:
    """:func:`fit_rig` of each seed, ``workers`` rigs at a time in spawned processes (the fits
    are independent and CPU-bound; a machine of two cores fits two at once). ``bagged``: the
    seeds read as rosbags recordings from ``records`` (None: all); the others are fitted from
    the arrays (:func:`rig_datasets_direct`)."""
    import multiprocessing
    import sys
    from concurrent.futures import ProcessPoolExecutor
    from itertools import repeat

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_set_path, initargs=(list(sys.path),)) as ex:
        where = [str(records) if bagged is None or s in bagged else None for s in seeds]
        return list(ex.map(fit_rig_in_process, seeds, repeat(str(module)), where))


def _set_path(path):
    import sys

    sys.path[:] = path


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
