"""Throughput of nip_twin.estimators.OnlineVibrationEstimator (samples per second).

    /work/devvenv/bin/python bench/bench_estimators.py [--seconds 10] [--fs 10000]

Measures, on a synthetic 80 Hz growing sinusoid with noise and a DC offset:
  * sample path: ``update(t, x)`` per sample (estimate() not called);
  * sample path + ``estimate()`` after every sample (what a naive per-message node does);
  * block path: ``update_block`` on blocks of 100, 1000 and all samples;
  * block path with ``trace=True`` on the whole record;
  * block path on blocks of 1000 with 1 % of the values NaN (the input accounting's slow path).
Each row is measured twice in the same run: with the default configuration (the sliding-window
fit of :mod:`nip_twin.estimators.window` on) and with ``window_s=0`` (the recursive stages
only, the estimator as it was before the window fit: the baseline); the ratio is the CPU
time with the window fit over the baseline's. Prints a markdown table. Numbers depend on the
machine; the record length is the signal duration in seconds at the given rate.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from nip_twin.estimators import (  # noqa: E402
    EstimatorConfig,
    OnlineVibrationEstimator,
    synthetic_signal,
)


def _best(fn, repeat):
    """Least CPU time (s) of this process over ``repeat`` calls (not wall time: the machine
    is shared)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="record length (s)")
    ap.add_argument("--fs", type=float, default=10000.0, help="sample rate (Hz)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N")
    args = ap.parse_args(argv)
    fs = args.fs
    t, x, _ = synthetic_signal(fs, 80.0, 0.5, 1e-6, duration_s=args.seconds, dc=1e-5,
                               snr_dB=30.0)
    tl, xl = t.tolist(), x.tolist()
    n = t.size
    cfgs = {"window": EstimatorConfig(sample_rate_Hz=fs),
            "baseline": EstimatorConfig(sample_rate_Hz=fs, window_s=0.0)}
    cfg = None

    def per_sample():
        e = OnlineVibrationEstimator(cfg)
        up = e.update
        for ti, xi in zip(tl, xl):
            up(ti, xi)

    def per_sample_estimate():
        e = OnlineVibrationEstimator(cfg)
        up, est = e.update, e.estimate
        for ti, xi in zip(tl, xl):
            up(ti, xi)
            est()

    def blocks(size):
        def run():
            e = OnlineVibrationEstimator(cfg)
            for i in range(0, n, size):
                e.update_block(t[i:i + size], x[i:i + size])
        return run

    def whole_trace():
        OnlineVibrationEstimator(cfg).update_block(t, x, trace=True)

    x_bad = x.copy()
    x_bad[np.random.default_rng(0).choice(n, n // 100, replace=False)] = np.nan

    def dirty_blocks():
        e = OnlineVibrationEstimator(cfg)
        for i in range(0, n, 1000):
            e.update_block(t[i:i + 1000], x_bad[i:i + 1000])

    rows = [("update() per sample", per_sample),
            ("update() + estimate() per sample", per_sample_estimate),
            ("update_block, blocks of 100", blocks(100)),
            ("update_block, blocks of 1000", blocks(1000)),
            (f"update_block, one block of {n}", blocks(n)),
            (f"update_block(trace=True), one block of {n}", whole_trace),
            ("update_block, blocks of 1000, 1 % NaN values", dirty_blocks)]
    print(f"fs = {fs:g} Hz, {n} samples, best of {args.repeat} (CPU time of this process); "
          f"load average at the start {os.getloadavg()[0]:.1f}:\n")
    print("| path | samples/s | x real time | baseline samples/s (window_s=0) | CPU ratio |")
    print("|---|---:|---:|---:|---:|")
    for name, fn in rows:
        dt = {}
        for key in ("baseline", "window"):
            cfg = cfgs[key]
            dt[key] = _best(fn, args.repeat)
        print(f"| {name} | {n / dt['window']:.3g} | {n / dt['window'] / fs:.3g} | "
              f"{n / dt['baseline']:.3g} | {dt['window'] / dt['baseline']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
