#!/usr/bin/env python3
"""The estimators' tables and figure in docs/monitor.md ("Measured accuracy", "On the
simulator's output"), measured now, not typed by hand.

    python docs/scripts/estimator_tables.py --accuracy-table
    python docs/scripts/estimator_tables.py --simulator-table
    python docs/scripts/estimator_tables.py --plot PATH

``--accuracy-table``: worst errors of :class:`nip_twin.estimators.OnlineVibrationEstimator` on
synthetic records (:func:`nip_twin.estimators.measure_accuracy`); ``--simulator-table``: the
estimators on the twin's own output against its rightmost characteristic root;
``--plot PATH``: that output's envelope against the prediction (PNG/SVG by extension; needs
matplotlib). Markdown on stdout.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.signal import hilbert

from nip_twin.analysis.roots import rightmost_roots
from nip_twin.estimators import EstimatorConfig, OnlineVibrationEstimator, measure_accuracy
from nip_twin.integrator import simulate
from nip_twin.model import first_order_system
from nip_twin.params import NipParameters

ACCURACY_HEADER = ("| fs (kHz) | f (Hz) | sigma (1/s) | noise | in-band SNR (dB) | record (s) | "
                   "amplitude err (%) | frequency err (Hz) | growth err (1/s) |\n"
                   "|---:|---:|---:|---|---:|---:|---:|---:|---:|")

#: length of the accuracy table's records (s)
RECORD_S = 3.0


def in_band_snr_dB(fs_Hz, snr_dB) -> float:
    """In-band SNR at the record's smallest amplitude: the full-band ``snr_dB`` of
    :func:`nip_twin.estimators.synthetic_signal` times (fs/2) / B_bp, B_bp the default
    band-pass's noise bandwidth (what the estimator's noise floor measures)."""
    est = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs_Hz))
    return snr_dB + 10 * np.log10(0.5 * fs_Hz / est.noise.bandwidth_bp_Hz)


def accuracy_row(fs_Hz, f_Hz, sigma_per_s, snr_dB=None, seeds=(0, 1, 2)) -> str:
    """One markdown row of :func:`accuracy_table` (worst over ``seeds`` when noisy)."""
    runs = [measure_accuracy(fs_Hz, f_Hz, sigma_per_s, snr_dB=snr_dB, seed=s, duration_s=RECORD_S)
            for s in (seeds if snr_dB is not None else (0,))]
    a, fr, g = (max(r[i] for r in runs) for i in range(3))
    noise = "none" if snr_dB is None else f"{snr_dB:g} dB"
    inband = "—" if snr_dB is None else f"{in_band_snr_dB(fs_Hz, snr_dB):.1f}"
    return (f"| {fs_Hz / 1000:g} | {f_Hz:g} | {sigma_per_s:+g} | {noise} | {inband} | {RECORD_S:g} | "
            f"{100 * a:.3f} | {fr:.4f} | {g:.4f} |")


def accuracy_table(seeds=(0, 1, 2)) -> str:
    """Markdown table of worst-case errors (see :func:`nip_twin.estimators.measure_accuracy`)
    on the test grid: fs in {1, 10} kHz, f in {40, 80, 200} Hz, sigma in {-1, 0, +1} 1/s,
    noise-free and SNR 20 dB (worst over ``seeds``), plus 80 Hz at SNR 12 dB (the frequency is valid from 12 dB in-band); 3 s records, DC
    offset 50 x amplitude, default config."""
    cases = [(fs, f, sg, snr) for fs in (1000.0, 10000.0) for f in (40.0, 80.0, 200.0)
             for sg in (-1.0, 0.0, 1.0) for snr in (None, 20.0)]
    cases += [(fs, 80.0, 0.0, 12.0) for fs in (1000.0, 10000.0)]  # beyond the test grid
    return "\n".join([ACCURACY_HEADER] + [accuracy_row(*c, seeds=seeds) for c in cases])


def simulator_table(speeds_mpm=(480.0, 490.0, 510.0, 520.0, 540.0), duration_s=6.0,
                    kick_m=1e-10) -> str:
    """Markdown table: the estimators on the twin's own output (``y = x1 - x2`` after a
    ``kick_m`` kick, default parameters, recorded at 10 kHz and, decimated, 1 kHz) against the
    rightmost characteristic root lambda: worst |sigma - Re lambda| and |f - Im lambda/2pi|
    over t > 3 s, and the amplitude at t = duration - 1 s against the offline Hilbert envelope
    (``scipy.signal.hilbert`` over t >= duration - 2 s)."""
    lines = ["| speed (m/min) | fs (kHz) | Re λ (1/s) | max abs(σ̂ − Re λ) (1/s) | "
             "Im λ/2π (Hz) | max abs(f̂ − Im λ/2π) (Hz) | amplitude vs Hilbert (%) |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    base = NipParameters.default()
    for v in speeds_mpm:
        p = base.with_values(speed_mpm=v)
        a0, a1 = first_order_system(p)
        lam = rightmost_roots(a0, a1, p.delay_s, count=1)[0].value
        for every in (1, 10):
            s = simulate(p, duration_s, kick_m=kick_m, record_every=every,
                         include_initial=False)
            y = s.x1 - s.x2
            fs = float(round(1.0 / float(np.median(np.diff(s.t)))))
            tr = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)).update_block(
                s.t, y, trace=True)
            late = s.t > 3.0
            es = np.max(np.abs(tr.growth_rate_per_s[late] - lam.real))
            ef = np.max(np.abs(tr.frequency_Hz[late] - lam.imag / (2 * np.pi)))
            seg = s.t >= duration_s - 2.0
            env = np.abs(hilbert(y[seg]))
            i = np.searchsorted(s.t[seg], duration_s - 1.0)
            j = np.searchsorted(s.t, duration_s - 1.0)
            ea = tr.amplitude[j] / env[i] - 1
            lines.append(f"| {v:g} | {fs / 1000:g} | {lam.real:+.4f} | {es:.2e} | "
                         f"{lam.imag / (2 * np.pi):.4f} | {ef:.2e} | {100 * ea:+.3f} |")
    return "\n".join(lines)


def plot_simulator_envelopes(path, speeds_mpm=(480.0, 490.0), duration_s=6.0,
                             kick_m=1e-10):
    """Figure (PNG/SVG by extension): the peaks of |y| of the twin's output, the online
    amplitude estimate (valid samples), and the prediction ``A e^(Re lambda t)`` of the
    rightmost root anchored at the peak nearest ``t = duration/2``; log scale. Needs
    matplotlib (imported here only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(speeds_mpm), figsize=(6 * len(speeds_mpm), 4),
                             squeeze=False)
    for ax, v in zip(axes[0], speeds_mpm):
        p = NipParameters.default().with_values(speed_mpm=v)
        a0, a1 = first_order_system(p)
        lam = rightmost_roots(a0, a1, p.delay_s, count=1)[0].value
        s = simulate(p, duration_s, kick_m=kick_m, include_initial=False)
        y = s.x1 - s.x2
        fs = float(round(1.0 / float(np.median(np.diff(s.t)))))
        tr = OnlineVibrationEstimator(EstimatorConfig(sample_rate_Hz=fs)).update_block(
            s.t, y, trace=True)
        ay = np.abs(y)
        pk = np.flatnonzero((ay[1:-1] > ay[:-2]) & (ay[1:-1] >= ay[2:])) + 1
        i = pk[np.argmin(np.abs(s.t[pk] - duration_s / 2))]
        pred = ay[i] * np.exp(lam.real * (s.t - s.t[i]))
        ok = tr.amplitude_valid
        ax.semilogy(s.t[pk], ay[pk], ".", color="0.6", ms=2,
                    label="peaks of |x1 − x2| (simulated)")
        ax.semilogy(s.t[ok], tr.amplitude[ok], "C0", lw=1.5, label="online amplitude estimate")
        ax.semilogy(s.t, pred, "C3--", lw=1, label=f"prediction e^(Re λ t), Re λ = "
                    f"{lam.real:+.3f} 1/s")
        ax.set_title(f"{v:g} m/min: σ̂ = {tr.growth_rate_per_s[-1]:+.4f} 1/s, "
                     f"f̂ = {tr.frequency_Hz[-1]:.3f} Hz")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("amplitude (m)")
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="The estimators' tables and figure in "
                                 "docs/monitor.md.")
    ap.add_argument("--accuracy-table", action="store_true",
                    help="print the measured accuracy table (markdown) used in docs/monitor.md")
    ap.add_argument("--simulator-table", action="store_true",
                    help="print the estimators vs the twin's rightmost root on simulated output")
    ap.add_argument("--plot", metavar="PATH",
                    help="write a figure of the online envelope vs the prediction (matplotlib)")
    args = ap.parse_args(argv)
    if args.plot:
        plot_simulator_envelopes(args.plot)
    if args.accuracy_table:
        print(accuracy_table())
    if args.simulator_table:
        print(simulator_table())
    if not (args.accuracy_table or args.simulator_table or args.plot):
        ap.print_help()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
