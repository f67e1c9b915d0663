"""RMS error / Cramér–Rao bound of the batch and the online estimator on synthetic records
(docs/monitor.md, "Estimation at the noise limit", issue 14 item 4).

    .venv/bin/python docs/scripts/crb_table.py [--seeds 20] [--quick]          # batch
    .venv/bin/python docs/scripts/crb_table.py --online [--seeds 20]           # online

Online table: one mode at the same (growth rate, frequency) points × SNR {10, 40} dB × fs
{1, 2.5, 10} kHz × record {2, 2.5, 5} s; the estimate at the record's end (amplitude there, so
the bound is the CRB of the amplitude at that time), against two bounds: that of the
estimator's own effective window (the raw samples of the sliding window of its last fit,
T_w = 1.5 s, nip_twin.estimators.window) and that of the whole record; "missed": records whose
last estimate is not valid -- a decay that has fallen under the noise floor, or a frequency
below its ``frequency_snr_dB`` (the right answer); "no fit": valid records whose last estimate
is not from the window fit (the recursive values).

Grid: (growth rate, frequency) ∈ {(−2, 40), (−1, 83), (0, 200), (+0.5, 120)} (1/s, Hz) ×
SNR {10, 40} dB × fs {1, 2.5, 10} kHz × length {0.5, 5} s × one mode or two (the second:
half the amplitude, growth rate 1 1/s lower, 0.55× the frequency). Record: A = 1 at t = 0,
phase 0.3 (second mode 1.0), white Gaussian noise of std s with A²/(2s²) = SNR; offset
estimated. Ratio = RMS over the seeds / the CRB of the first (dominant) mode with all
parameters of all modes and the offset unknown. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator  # noqa: E402
from nip_twin.estimators.batch import estimate_modes  # noqa: E402
from nip_twin.estimators.crb import rms_over_crb  # noqa: E402

POINTS = [(-2.0, 40.0), (-1.0, 83.0), (0.0, 200.0), (0.5, 120.0)]


def _batch(t, x):
    m = estimate_modes(t, x).dominant_mode
    return None if m is None else (m.amplitude, m.growth_rate_per_s, m.frequency_Hz)


class _Online:
    """fit(t, x) for rms_over_crb: the online estimator's last estimate if valid; records the
    effective window of its last fit and counts valid estimates without one."""

    def __init__(self):
        self.span = None
        self.no_fit = 0

    def __call__(self, t, x):
        est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=round(1.0 / (t[1] - t[0]))))
        est.update_block(t, x)
        e = est.estimate()
        if not e.valid:
            return None
        res = est.window.result
        if res is None:
            self.no_fit += 1
        else:
            span = est.window.span(res[0])
            if self.span is not None and abs(span[1] - self.span[1]) > 1e-9:
                raise RuntimeError(f"window end {span[1]} differs between seeds ({self.span[1]})")
            self.span = span
        return e.amplitude, e.growth_rate_per_s, e.frequency_Hz


def online_table(seeds: int) -> None:
    keys = ("amplitude", "growth_rate_per_s", "frequency_Hz")
    print(f"RMS error / CRB, online estimator (defaults: window fit T_w 1.5 s, hop 0.2 s), "
          f"{seeds} seeds per row; bound of the estimator's window (its last fit's 1.5 s) and "
          f"of the whole record\n")
    print("| σ (1/s) | f (Hz) | SNR (dB) | fs (kHz) | length (s) | window: amplitude | growth rate | "
          "frequency | record: amplitude | growth rate | frequency | missed | no fit |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst = 0.0
    for (sig, f), snr, fs, dur in itertools.product(POINTS, (10.0, 40.0), (1000.0, 2500.0, 10000.0),
                                                    (2.0, 2.5, 5.0)):
        end = (int(round(dur * fs)) - 1) / fs
        mode = [(1.0, sig, f, 0.3)]
        probe = _Online()
        rms_over_crb(probe, fs, dur, mode, snr, range(1), amplitude_at_s=end)   # the window
        fit = _Online()
        fit.span = probe.span
        r = rms_over_crb(fit, fs, dur, mode, snr, range(seeds), amplitude_at_s=end,
                         window_s=probe.span)
        if r["n"] and fit.span is not None:
            worst = max(worst, *(r["window_" + k] for k in keys))
        win = " | ".join("—" if r["n"] == 0 or fit.span is None else f"{r['window_' + k]:.2f}"
                         for k in keys)
        rec = " | ".join("—" if r["n"] == 0 else f"{r[k]:.2f}" for k in keys)
        print(f"| {sig:+g} | {f:g} | {snr:g} | {fs / 1e3:g} | {dur:g} | {win} | {rec} | "
              f"{r['missed']} | {fit.no_fit} |", flush=True)
    print(f"\nLargest ratio to the window's bound: {worst:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="records per row (default 20)")
    ap.add_argument("--quick", action="store_true", help="one point, 1 kHz only, 5 seeds")
    ap.add_argument("--online", action="store_true", help="the online estimator's table instead")
    args = ap.parse_args(argv)
    if args.online:
        online_table(args.seeds)
        return
    points, rates, seeds = POINTS, (1000.0, 2500.0, 10000.0), args.seeds
    if args.quick:
        points, rates, seeds = POINTS[1:2], (1000.0,), 5
    print(f"RMS error / CRB, batch estimator, {seeds} seeds per row\n")
    print("| σ (1/s) | f (Hz) | SNR (dB) | fs (kHz) | length (s) | modes | amplitude | growth rate | frequency | missed |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for (sig, f), snr, fs, dur, n_modes in itertools.product(points, (10.0, 40.0), rates, (0.5, 5.0), (1, 2)):
        modes = [(1.0, sig, f, 0.3)] + ([(0.5, sig - 1.0, 0.55 * f, 1.0)] if n_modes == 2 else [])
        r = rms_over_crb(_batch, fs, dur, modes, snr, range(seeds))
        print(f"| {sig:+g} | {f:g} | {snr:g} | {fs / 1e3:g} | {dur:g} | {n_modes} | {r['amplitude']:.2f} | "
              f"{r['growth_rate_per_s']:.2f} | {r['frequency_Hz']:.2f} | {r['missed']} |", flush=True)


if __name__ == "__main__":
    main()
