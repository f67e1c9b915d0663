#!/usr/bin/env python3
"""Draw docs/img/monitor_envelope.png: the monitor's online envelope of a simulated run
against the twin's prediction (docs/monitor.md).

    python docs/scripts/plot_monitor_envelope.py docs/img/monitor_envelope.png --duration-s 20

Simulated samples (default parameters at the given speed [m/min] and thickness [mm], 1 kHz)
go through the monitor's estimator; the figure shows the online amplitude, the prediction
e^(Re λ t) through the envelope at 2 s, and the predicted limit-cycle amplitude. Prints the
numbers drawn.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from nip_twin.integrator import NipIntegrator
from nip_twin.monitor import SIGNAL_TEXT, SIGNAL_UNITS, SIGNALS, VibrationMonitor
from nip_twin.params import NipParameters


def plot_envelope(path, speed_mpm: float = 480.0, thickness_mm: float = 1.0, duration_s: float = 30.0,
                  initial_x1_m: float = 1e-7, signal: str = "x1_minus_x2", fs_Hz: float = 1000.0) -> dict:
    """Figure: the monitor's online envelope of a simulated run against the prediction
    (e^(Re λ t) through the envelope at 2 s, and the predicted limit-cycle amplitude).
    Returns the numbers drawn. Needs matplotlib (imported here only)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = NipParameters.default().with_values(speed_mpm=speed_mpm, thickness_mm=thickness_mm)
    dt = 1e-4
    every = int(round(1.0 / (fs_Hz * dt)))
    integ = NipIntegrator(p, dt_s=dt, initial=(initial_x1_m, 0.0, 0.0, 0.0), record_every=every)
    mon = VibrationMonitor(signal, fs_Hz, worker_mode="inline")
    mon.set_operating_point(p)
    pred = mon.worker.lookup()[0]
    ts, amps, oks, grs = [], [], [], []
    first = integ.current_sample()
    blocks = [first] + [integ.advance_steps(every * int(fs_Hz * 0.1))
                        for _ in range(int(round(duration_s / 0.1)))]
    for b in blocks:
        vals = {"x1": b.x1, "x1_minus_x2": b.x1 - b.x2, "force": b.force}[signal]
        tr = mon.estimator.update_block(b.t, vals, trace=True)
        ts.append(tr.t)
        amps.append(tr.amplitude)
        oks.append(tr.amplitude_valid)
        grs.append(np.where(tr.growth_rate_valid, tr.growth_rate_per_s, np.nan))
    t, a, ok = np.concatenate(ts), np.concatenate(amps), np.concatenate(oks)
    gr = np.concatenate(grs)
    lin = (t >= 2.0) & (t <= 8.0) & np.isfinite(gr)      # linear phase: amplitude < 4 % of the cycle
    st = mon.status(now=time.monotonic())
    cyc = pred.cycle_amplitude(signal)
    i2 = np.flatnonzero(ok & (t >= 2.0))
    anchor_t, anchor_a = (float(t[i2[0]]), float(a[i2[0]])) if i2.size else (0.0, float("nan"))
    line = anchor_a * np.exp(pred.growth_rate_per_s * (t - anchor_t))
    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=120)
    unit = SIGNAL_UNITS[signal]
    ax.semilogy(t[ok], a[ok], "C0", lw=1.6, label=f"monitor: online amplitude of {SIGNAL_TEXT[signal]}")
    lim = (a[ok].min() * 0.5, max(a[ok].max(), cyc if math.isfinite(cyc) else 0) * 2)
    ax.semilogy(t, line, "C3--", lw=1, label=f"prediction e^(Re λ t), Re λ = {pred.growth_rate_per_s:+.3f} 1/s")
    if math.isfinite(cyc):
        ax.axhline(cyc, color="C2", ls=":", lw=1.5,
                   label=f"predicted {pred.cycle_kind} cycle {cyc:.3g} {unit} ({pred.cycle_source}, "
                         f"s_c = {pred.cycle_crossing_m * 1e3:.4f} mm)")
    ax.set_ylim(*lim)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"amplitude ({unit})")
    ax.set_title(f"{speed_mpm:g} m/min, {thickness_mm:g} mm: settled {st.estimate.amplitude:.3g} {unit}, "
                 f"regime {st.regime_name}")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    mon.close()
    return {"speed_mpm": speed_mpm, "thickness_mm": thickness_mm, "signal": signal,
            "predicted_growth_rate_per_s": pred.growth_rate_per_s,
            "predicted_cycle_amplitude": cyc, "cycle_kind": pred.cycle_kind,
            "max_abs_growth_error_2_to_8_s": float(np.max(np.abs(gr[lin] - pred.growth_rate_per_s)))
            if lin.any() else float("nan"),
            "final_amplitude": st.estimate.amplitude, "final_growth_rate_per_s": st.estimate.growth_rate_per_s,
            "final_regime": st.regime_name}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="PNG file (docs/img/monitor_envelope.png)")
    ap.add_argument("--speed-mpm", type=float, default=480.0, help="surface speed [m/min] (480)")
    ap.add_argument("--thickness-mm", type=float, default=1.0, help="cover thickness [mm] (1.0)")
    ap.add_argument("--duration-s", type=float, default=30.0, help="simulated time [s] (30)")
    ap.add_argument("--signal", choices=SIGNALS, default="x1_minus_x2", help="measured signal")
    a = ap.parse_args(argv)
    if not (math.isfinite(a.duration_s) and 2.0 < a.duration_s <= 3600.0):
        ap.error(f"--duration-s = {a.duration_s!r} is out of range: allowed (2, 3600] s")
    out = plot_envelope(a.out, a.speed_mpm, a.thickness_mm, a.duration_s, signal=a.signal)
    for k, v in out.items():
        print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
