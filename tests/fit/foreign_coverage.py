"""The coverage table of docs/calibration.md section 5 over foreign random rigs (slow; not in CI).

    NIP_TWIN_JITCDDE_CACHE=/tmp/jitcdde python tests/fit/foreign_coverage.py --rigs 100 [--json out.json]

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

from foreign_fits import fit_rig, rig_seeds  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rigs", type=int, default=10)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--records", type=Path, help="a directory of records this script wrote before (reused)")
    args = ap.parse_args(argv)
    from tests.foreign import jitc, rigs

    work = Path(tempfile.mkdtemp(prefix="foreign_cov_"))
    records = args.records or work / "records"
    cache, state = {}, {}

    def record(kind="growing", seed=0):
        if (kind, seed) not in cache:
            path = records / f"{kind}_{seed}"
            if path.exists():        # written by rigs.make_record before: its path and truth suffice
                cache[(kind, seed)] = rigs.ForeignRecord(path, rigs.operating_point(seed, kind)[0], kind, seed,
                                                         {}, {}, dict(rigs.NOISE), 0.0)
            else:
                if "module" not in state:
                    state["module"] = jitc.compiled_module(Path(os.environ.get("NIP_TWIN_JITCDDE_CACHE")
                                                                or work / "jitcdde"))
                cache[(kind, seed)] = rigs.make_record(state["module"], records, kind, seed)
        return cache[(kind, seed)]

    rows, per = [], {}
    print("| rig | max residual / noise | determined (inside / all) | not determined | combinations fixed "
          "| max crit. thickness error | max chatter frequency error |")
    print("|---|---|---|---|---|---|---|")
    for seed in rig_seeds(args.rigs, args.first):
        f = fit_rig(record, seed)
        r = f["result"]
        for n, ok in f["pairs"]:
            a = per.setdefault(n, [0, 0])
            a[0] += ok
            a[1] += 1
        nd = [n for n, v in r.verdicts.items() if v.status != "determined"]
        ds = max(abs(b / a - 1) for a, b, _, _ in f["stability"])
        df = max(abs(d - c) for _, _, c, d in f["stability"])
        row = {"rig": seed, "max_ratio": max(f["ratios"]), "inside": sum(ok for _, ok in f["pairs"]),
               "determined": len(f["pairs"]), "not_determined": nd,
               "combinations": [c["text"] for c in r.combinations], "thickness_rel_error": ds,
               "frequency_error_Hz": df, "time_s": r.time_s}
        rows.append(row)
        print(f"| {seed} | {row['max_ratio']:.3f} | {row['inside']} / {row['determined']} | {', '.join(nd) or '—'} "
              f"| {'; '.join(row['combinations']) or '—'} | {ds:.2e} | {df:.3f} Hz |", flush=True)
    inside = sum(r["inside"] for r in rows)
    total = sum(r["determined"] for r in rows)
    print(f"\n{inside} of {total} determined intervals hold the truth ({100.0 * inside / max(total, 1):.1f} %) "
          f"over {len(rows)} rigs; per parameter: " + ", ".join(f"{n} {a}/{b}" for n, (a, b) in per.items()))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "per_parameter": per}, indent=1))


if __name__ == "__main__":
    main()
