"""Figures of the analysis: stability chart, bifurcation diagrams, time histories (PNG).

Matplotlib with the Agg backend (no display needed). Every figure function also returns the
numbers it drew, so the report writes them as JSON beside the PNG.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .analysis.bifurcation import Diagram, bifurcation_diagram  # noqa: E402
from .atomic import save_figure, write_text  # noqa: E402
from .analysis.stability import stability_chart  # noqa: E402
from .integrator import simulate  # noqa: E402
from .params import NipParameters  # noqa: E402

PAPER_SPEEDS_MPM = (480.0, 490.0, 510.0, 520.0, 540.0)


def chart_figure(params: NipParameters, out: Path, speeds_mpm=(450.0, 570.0), thickness_mm=(0.7, 1.4),
                 n=200, progress=None, draws=None) -> dict:
    """Stability lobes over speed × thickness; stable side shaded, paper speeds marked.

    ``draws``: parameter sets sampled from a fit's distribution (nip_twin.fit): the fraction
    of them unstable at each point is drawn as the uncertain boundary (dashed: 5 % and 95 %
    unstable) and returned as ``unstable_probability``."""
    v = np.linspace(*speeds_mpm, n)
    s = np.linspace(*thickness_mm, n)
    counts = stability_chart(params, v / 60, s * 1e-3, progress=progress)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    ax.contourf(v, s, (counts == 0).astype(float), levels=[-0.5, 0.5, 1.5], colors=["#f4b6b6", "#cfe8cf"])
    ax.contour(v, s, (counts == 0).astype(float), levels=[0.5], colors="k", linewidths=0.7)
    prob = None
    if draws:
        from .fit.predict import unstable_fraction

        prob = unstable_fraction(draws, v / 60, s * 1e-3)
        ax.contour(v, s, prob, levels=[0.05, 0.95], colors=["#1a5e1a", "#8b0000"], linewidths=0.8,
                   linestyles="--")
    for sp in PAPER_SPEEDS_MPM:
        ax.axvline(sp, color="#335", lw=0.8, ls="--")
        ax.text(sp, thickness_mm[1], f"{sp:g}", ha="center", va="bottom", fontsize=7)
    ax.axhline(params.thickness_m * 1e3, color="#777", lw=0.6)
    ax.set_xlabel("speed [m/min]")
    ax.set_ylabel("cover thickness s [mm]")
    ax.set_title(f"Stability chart (green: stable; hold {params.hold})"
                 + (f"; dashed: 5 % / 95 % of {len(draws)} fitted draws unstable" if draws else ""), fontsize=9)
    fig.tight_layout()
    try:
        save_figure(fig, out)
    finally:
        plt.close(fig)
    out = {"speed_mpm": v.tolist(), "thickness_mm": s.tolist(), "unstable_roots": counts.tolist(),
           "hold": params.hold}
    if prob is not None:
        out["unstable_probability"] = prob.tolist()
        out["draws"] = len(draws)
    return out


def _draw_diagram(ax, d: Diagram, color, label):
    s_mm = d.thickness_m * 1e3
    ax.plot(s_mm, d.amplitude_small_start_m * 1e3, "o", ms=3, color=color, label=f"{label}: sim, small start")
    ax.plot(s_mm, d.amplitude_large_start_m * 1e3, "x", ms=4, color=color, label=f"{label}: sim, large start")
    for (ss, amp), hp in zip(d.branches, d.hopf):
        ax.plot(ss * 1e3, amp * 1e3, ":", color=color, lw=0.8)
    for rows in d.orbits or []:
        for a, b in zip(rows[:-1], rows[1:]):
            stable = a["stable"] and b["stable"]
            ax.plot([a["thickness_m"] * 1e3, b["thickness_m"] * 1e3],
                    [a["amplitude_x1_m"] * 1e3, b["amplitude_x1_m"] * 1e3],
                    "-" if stable else "--", color=color, lw=1.6 if stable else 1.0)


def diagrams_for(params: NipParameters, speeds_mpm, thickness_mm=(0.7, 1.4), n=29, duration_s=60.0,
                 progress=None) -> dict:
    """{speed_mpm: Diagram} on n thicknesses in the range."""
    s = np.linspace(*thickness_mm, n) * 1e-3
    return {float(v): bifurcation_diagram(params.with_values(speed_mpm=float(v)), s, duration_s=duration_s,
                                          progress=progress) for v in speeds_mpm}


def bifurcation_figure(diagrams: dict, out: Path, title: str = "") -> dict:
    """Amplitude of x1 vs s at each speed: simulation (dots: small start; crosses: large
    start), the exact periodic orbits (solid: stable, dashed: unstable) and the normal form
    (dotted)."""
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for color, (v, d) in zip(("C0", "C1", "C2", "C3", "C4"), diagrams.items()):
        _draw_diagram(ax, d, color, f"{v:g} m/min, τ = {d.delay_s:.4f} s")
    ax.set_xlabel("cover thickness s [mm]")
    ax.set_ylabel("amplitude of x1 [mm]")
    ax.set_ylim(0, None)
    ax.legend(fontsize=6, ncol=2)
    ax.set_title(title or "Bifurcation diagram (orbits: solid stable, dashed unstable; dotted: normal form)",
                 fontsize=9)
    fig.tight_layout()
    try:
        save_figure(fig, out)
    finally:
        plt.close(fig)
    return {"diagrams": [d.as_dict() for d in diagrams.values()]}


def time_history_figure(params: NipParameters, out: Path, speeds_mpm=PAPER_SPEEDS_MPM, duration_s=100.0,
                        kick_m=1e-6, progress=None) -> dict:
    """x1 vs t, force vs t and force vs contact half-width at each speed (paper's Fig. 5)."""
    fig, axes = plt.subplots(len(speeds_mpm), 3, figsize=(10, 2.0 * len(speeds_mpm)), dpi=110)
    data = []
    for row, v in zip(np.atleast_2d(axes), speeds_mpm):
        q = params.with_values(speed_mpm=float(v))
        r = simulate(q, duration_s, kick_m=kick_m, record_every=10)
        row[0].plot(r.t, r.x1 * 1e3, lw=0.5)
        row[0].set_ylabel(f"{v:g} m/min\nx1 [mm]", fontsize=8)
        row[1].plot(r.t, r.force / 1e3, lw=0.5)
        row[1].set_ylabel("N [kN]", fontsize=8)
        tail = r.t > duration_s - 2.0
        # a decayed run has collapsed to a point at the end: show its whole loop instead
        shown = tail if np.ptp(r.force[tail]) > 1e-3 * r.force[0] else slice(None)
        row[2].plot(r.half_width[shown] * 1e3, r.force[shown] / 1e3, lw=0.5)
        row[2].set_ylabel("N [kN]", fontsize=8)
        data.append({"speed_mpm": v, "max_abs_x1_last_2s_m": float(np.max(np.abs(r.x1[tail]))),
                     "force_range_last_2s_N": [float(r.force[tail].min()), float(r.force[tail].max())],
                     "contact_lost_samples": int(r.contact_lost.sum())})
        if progress:
            progress(1)
    for ax in np.atleast_2d(axes)[-1]:
        ax.set_xlabel("")
    np.atleast_2d(axes)[-1][0].set_xlabel("t [s]")
    np.atleast_2d(axes)[-1][1].set_xlabel("t [s]")
    np.atleast_2d(axes)[-1][2].set_xlabel("contact half-width a [mm] (last 2 s, or all if decayed)")
    fig.suptitle(f"Time histories at s = {params.thickness_m * 1e3:g} mm from a {kick_m:g} m kick", fontsize=9)
    fig.tight_layout()
    try:
        save_figure(fig, out)
    finally:
        plt.close(fig)
    return {"thickness_m": params.thickness_m, "duration_s": duration_s, "runs": data}


def write_json(path: Path, data: dict) -> None:
    write_text(path, json.dumps(data, indent=1, default=float))
