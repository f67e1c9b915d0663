#!/usr/bin/env python3
"""Coverage of the online estimator's 95 % intervals near the noise floor (docs/monitor.md,
"Valid means within its interval"; issue 22 item 1), measured now:

    .venv/bin/python docs/scripts/coverage_table.py [--seeds 200]

Rows: fs {1, 2.5, 10} kHz × growth rate σ {−0.5, 0, +0.5} 1/s × in-band SNR at the record's
end {6, 7, 8, 10, 15, 20, 30} dB (the SNR the estimator reports), 83 Hz, 3 s records, the
estimates read at 1.5, 2, 2.5 and 3 s (:func:`nip_twin.estimators.coverage.interval_coverage`).
Per quantity: the share of seeds flagged valid at 3 s, and the lowest share, over the
checkpoints where at least 10 % of the seeds are valid, of valid estimates whose ±1.96·se
interval holds the truth ("—": valid nowhere). Markdown on stdout.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from nip_twin.estimators.coverage import interval_coverage  # noqa: E402

RATES_HZ = (1000.0, 2500.0, 10000.0)
SIGMAS = (-0.5, 0.0, 0.5)
SNRS_DB = (6.0, 7.0, 8.0, 10.0, 15.0, 20.0, 30.0)
CHECKS_S = (1.5, 2.0, 2.5, 3.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=200)
    a = ap.parse_args()
    print(f"{a.seeds} seeds per row; valid: share flagged valid at 3 s; covered: lowest share of "
          "valid estimates within ±1.96·se over the checkpoints 1.5–3 s\n")
    print("| fs (kHz) | σ (1/s) | SNR (dB) | amplitude valid | covered | frequency valid | covered | "
          "growth valid | covered |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for fs, sig, snr in itertools.product(RATES_HZ, SIGMAS, SNRS_DB):
        c = interval_coverage(fs, snr, sig, seeds=range(a.seeds), checks_s=CHECKS_S)
        worst, valid = c.worst(), c.valid[-1] / c.seeds
        cells = " | ".join(f"{v:.2f} | " + ("—" if w != w else f"{w:.3f}") for v, w in zip(valid, worst))
        print(f"| {fs / 1000:g} | {sig:+g} | {snr:g} | {cells} |", flush=True)


if __name__ == "__main__":
    main()
