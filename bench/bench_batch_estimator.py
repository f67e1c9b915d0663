"""Batch estimator: one 30 s, 10 kHz record (300 000 samples) through estimate_modes.

    .venv/bin/python bench/bench_batch_estimator.py [--json out.json] [--quick]

Record: 60 kN static force + a 50 N mode at 83 Hz (σ = −0.2 1/s) + a 20 N mode at 45 Hz
(σ = −1 1/s) + white noise (SNR 20 dB for the 83 Hz mode at the start). Baselines in the same
run and process: ``scipy.signal.sosfiltfilt`` (order-4 Butterworth band-pass, the usual
zero-phase pre-filter of an offline analysis) and ``numpy.fft.rfft`` of the same record.
Goal: < 1 s wall time. BLAS threads default to 1 (OPENBLAS_NUM_THREADS / OMP_NUM_THREADS
unless already set): the fit works on tall, thin matrices (N × ≤ 13), where a second BLAS
thread only adds synchronisation (on the shared 2-core machine it doubled the CPU time).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from _common import best_of, cli, finish, row  # noqa: E402

BENCH = "h. batch estimator"


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    import numpy as np
    from scipy import signal

    from nip_twin.estimators.batch import estimate_modes
    from nip_twin.estimators.crb import model

    fs, dur = 10000.0, 30.0
    t = np.arange(int(fs * dur)) / fs
    modes = [(50.0, -0.2, 83.0, 0.3), (20.0, -1.0, 45.0, 1.0)]
    s = 50.0 / np.sqrt(2 * 10.0**2)
    x = model(t, modes, 60e3) + s * np.random.default_rng(0).standard_normal(t.size)
    repeat = 2 if args.quick else 5
    estimate_modes(t[:20000], x[:20000])                      # first-call imports/caches
    fit = best_of(lambda: estimate_modes(t, x), repeat)
    sos = signal.butter(4, (10.0, 360.0), btype="bandpass", fs=fs, output="sos")
    filt = best_of(lambda: signal.sosfiltfilt(sos, x), repeat)
    fft = best_of(lambda: np.fft.rfft(x), repeat)
    e = fit.out
    m = e.dominant_mode
    note = (f"{len(e.modes)} modes; dominant {m.frequency_Hz:.4f} Hz, {m.growth_rate_per_s:+.4f} 1/s; "
            f"decimated ×{e.decimation} to {e.n_fitted} samples; "
            f"BLAS threads {os.environ['OPENBLAS_NUM_THREADS']}")
    rows = [row(BENCH, "estimate_modes, 30 s at 10 kHz (wall)", fit.wall, "s",
                "scipy.signal.sosfiltfilt of the record", filt.wall, goal="value < 1 s",
                cpu_ratio=fit.cpu / filt.cpu, note=note),
            row(BENCH, "estimate_modes, 30 s at 10 kHz (CPU)", fit.cpu, "s",
                "numpy.fft.rfft of the record", fft.cpu, note="CPU time of this process")]
    finish(args, rows)


if __name__ == "__main__":
    main()
