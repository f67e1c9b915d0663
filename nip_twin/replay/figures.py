"""The replay's figure (``nip-twin replay --plot``) and residuals table (``--table``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from ..atomic import save_figure
from ..params import NipParameters
from .report import SIGNAL_NAMES, ReplayReport

__all__ = ["plot_replay", "residuals_table"]


def plot_replay(report: ReplayReport, traces: dict, path) -> None:
    """Figure: recorded vs free-running twin signal, their difference, and the measured envelope
    (µm or kN) with its linear phase beside the twin's predicted cycle amplitudes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    force = report.signal == "force"
    scale, unit = (1e-3, "kN") if force else (1e6, "µm")
    name = SIGNAL_NAMES.get(report.signal, report.signal)
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(traces["t"], traces["meas"] * scale, lw=0.6, label=f"recorded {name}")
    ax[0].plot(traces["t_twin"], traces["twin"] * scale, lw=0.6, ls="--", label=f"free-running twin {name}")
    ax[0].set_ylabel(f"{name} ({unit})")
    ax[0].legend(loc="upper left", fontsize=8)
    ax[0].set_title(f"{Path(report.path).name}: {report.speed_mpm:.4g} m/min, {report.thickness_mm:.4g} mm; "
                    f"measured {report.measured_regime}, predicted {report.predicted_regime}")
    tt = traces["t_twin"]
    if np.isfinite(traces["twin"]).any():
        idx = np.clip(np.searchsorted(traces["t"], tt), 0, traces["t"].size - 1)
        ax[1].plot(tt, (traces["meas"][idx] - traces["twin"]) * scale, lw=0.6, color="C3")
    ax[1].set_ylabel(f"recorded − twin ({unit})")
    m = traces["measurement"]
    if m.t_env.size:
        ax[2].semilogy(m.t_env, m.env * scale, ".", ms=3, color="C0", label="measured envelope")
    if report.linear_phase_s is not None:
        ax[2].axvspan(*report.linear_phase_s, color="C0", alpha=0.1, label="linear phase")
    if math.isfinite(report.predicted_limit_cycle_amplitude):
        ax[2].axhline(report.predicted_limit_cycle_amplitude * scale, color="C2", ls="--",
                      label=f"twin ({report.limit_cycle_source}): {report.limit_cycle}")
    big = report.stable_limit_cycle_amplitude
    if math.isfinite(big) and big != report.predicted_limit_cycle_amplitude:
        ax[2].axhline(big * scale, color="C4", ls="--", label="twin: coexisting stable cycle")
    ax[2].set_ylabel(f"amplitude of {name} ({unit})")
    ax[2].set_xlabel("t from the first sample (s)")
    ax[2].legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)      # whole or not at all (nip_twin/atomic.py)
    plt.close(fig)


def residuals_table(paths, base_params: Optional[NipParameters] = None) -> str:
    """Markdown table of the replay of each bag, with all its nip topics (signal x1 − x2) and
    with its force and operating-point topics only (docs/bags.md)."""
    from ..bags import FORCE_TYPE, OP_TYPE, BagReader
    from .run import replay_recording

    rows = ["| bag | signal | samples | innovation / noise | RMS x1 res. (µm) | RMS x1 (µm) | RMS force res. (kN) | "
            "amplitude at the end (µm or kN) | f linear phase (Hz) | σ linear phase (1/s) | Re λ (1/s) | "
            "regime meas. / pred. |",
            "|---|---|---:|---:|---:|---:|---:|---|---|---|---|---|"]
    for p in paths:
        for topics, label in ((None, "y"), ("force", "force")):
            sel = None
            if topics == "force":
                chans = BagReader(p).scan()
                sel = [k for k, c in chans.items() if c.msgtype in (FORCE_TYPE, OP_TYPE)]
            r = replay_recording(p, base_params=base_params, topics=sel)
            f = lambda v, s=".3g", k=1.0: "absent" if not math.isfinite(v) else format(v * k, s)  # noqa: E731
            ak = 1e-3 if r.signal == "force" else 1e6
            rows.append(
                f"| {Path(p).name} | {r.signal} | {r.samples} | {f(r.innovation_ratio)} | "
                f"{f(r.rms_x1_residual_m, k=1e6)} | {f(r.rms_x1_m, k=1e6)} | {f(r.rms_force_residual_N, k=1e-3)} | "
                f"{f(r.measured_amplitude, k=ak)} | {f(r.measured_frequency_Hz, '.2f')} | "
                f"{f(r.measured_growth_rate_per_s, '+.3f')} | {f(r.predicted_growth_rate_per_s, '+.3f')} | "
                f"{r.measured_regime} / {r.predicted_regime} |")
    return "\n".join(rows)
