"""The coverage table of docs/calibration.md section 5 over foreign random rigs (slow; not in CI).

    NIP_TWIN_JITCDDE_CACHE=/tmp/jitcdde python tests/fit/foreign_coverage.py --rigs 100 [--json out.json]
    python tests/fit/foreign_coverage.py --rigs 10 --bagged 1,3     # the default tier's ten rigs

For the first N rigs with a growing and a decaying point (tests/foreign/rigs.py), both
records from jitcdde with noise on every signal, beginning mid-vibration, fitted from the
packaged defaults with the default free list: per rig the largest residual / noise, the
determined parameters and whether their 95 % intervals hold the truth, the combinations
the records fix where a parameter is not determined, and the fitted twin's critical
thickness and chatter frequency errors at each record's point; then the totals per
parameter. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
_HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(_HERE.parents[1]), str(_HERE)]

import numpy as np  # noqa: E402

from nip_twin.fit import coordinates  # noqa: E402
from foreign_fits import TEN_RIGS, fit_rigs, rig_seeds_parallel  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=10)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--records", type=Path, help="a directory of records this script wrote before (reused)")
    ap.add_argument("--bagged", default="all",
                    help="rigs read as rosbags recordings: 'all' (default), 'none' (jitcdde's arrays with "
                         "their noise, no rosbags round trip), or seeds separated by commas; the default "
                         "tier's test: --rigs 10 --bagged 1,3")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args(argv)
    from tests.foreign import jitc

    work = Path(tempfile.mkdtemp(prefix="foreign_cov_"))
    records = args.records or work / "records"
    module = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE") or work / "jitcdde"))
    seeds = TEN_RIGS if (args.rigs, args.first) == (10, 0) else rig_seeds_parallel(args.rigs, args.first,
                                                                                   args.workers)
    bagged = None if args.bagged == "all" else (() if args.bagged == "none" else
                                                tuple(int(x) for x in args.bagged.split(",")))
    fits = fit_rigs(seeds, module, records, workers=args.workers, bagged=bagged)

    rows, per = [], {}
    print("| rig | max residual / noise | determined: inside / all | Mahalanobis (χ², 8 dof) | not determined "
          "| combinations fixed | max crit. thickness error | max chatter frequency error |")
    print("|---|---|---|---|---|---|---|---|")
    for f in fits:
        seed = f["seed"]
        r = f["result"]
        for n, ok in f["pairs"]:
            a = per.setdefault(n, [0, 0])
            a[0] += ok
            a[1] += 1
        nd = [n for n, v in r.verdicts.items() if v.status != "determined"]
        ds = max(abs(b / a - 1) for a, b, _, _ in f["stability"])
        df = max(abs(d - c) for _, _, c, d in f["stability"])
        truth = f["truths"][0]
        du = r.u - np.array([coordinates.to_fit(n, getattr(truth, n)) for n in r.free])
        maha = float(du @ np.linalg.solve(r.covariance, du))
        row = {"rig": seed, "max_ratio": max(f["ratios"]), "inside": sum(ok for _, ok in f["pairs"]),
               "mahalanobis": maha, "verdict": "determined" if f["pairs"] else
               "; ".join(sorted({v.reason for v in r.verdicts.values()})),
               "determined": len(f["pairs"]), "not_determined": nd,
               "combinations": [c["text"] for c in r.combinations], "thickness_rel_error": ds,
               "frequency_error_Hz": df, "time_s": r.time_s}
        rows.append(row)
        verdict = f"{row['inside']} / {row['determined']}" if f["pairs"] else f"no verdict ({row['verdict']})"
        nd_text = ", ".join(n for n in nd if r.verdicts[n].status != "no verdict") or "—"
        print(f"| {seed} | {row['max_ratio']:.3f} | {verdict} | {maha:.1f} | {nd_text} "
              f"| {'; '.join(row['combinations']) or '—'} | {ds:.1e} | {df:.4f} Hz |", flush=True)
    inside = sum(r["inside"] for r in rows)
    total = sum(r["determined"] for r in rows)
    print(f"\n{inside} of {total} determined intervals hold the truth ({100.0 * inside / max(total, 1):.1f} %) "
          f"over {len(rows)} rigs; per parameter: " + ", ".join(f"{n} {a}/{b}" for n, (a, b) in per.items()))
    given = [r for r in rows if r["determined"]]
    print(f"Mahalanobis distance of the truth, summed over the {len(given)} rigs with verdicts: "
          f"{sum(r['mahalanobis'] for r in given):.1f} (expected {8 * len(given)} where the covariance is right)")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "per_parameter": per}, indent=1))


if __name__ == "__main__":
    main()
