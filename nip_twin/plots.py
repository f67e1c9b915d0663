"""Figures of the analysis: stability chart, bifurcation diagrams, time histories (PNG).

Matplotlib with the Agg backend (no display needed). Every figure function also returns the
numbers it drew, so the report writes them as JSON beside the PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .analysis.bifurcation import Diagram, bifurcation_diagram  # noqa: E402
from .atomic import save_figure, write_text  # noqa: E402
from .analysis.stability import stability_chart  # noqa: E402
from .integrator import simulate  # noqa: E402
from .jsonout import dumps  # noqa: E402
from .params import NipParameters  # noqa: E402

PAPER_SPEEDS_MPM = (480.0, 490.0, 510.0, 520.0, 540.0)
#: Grid points per axis of the chart's drawn regions and boundary (the exact count, ~0.2 s).
FINE_GRID = 800


def chart_figure(params: NipParameters, out: Path, speeds_mpm=(450.0, 570.0), thickness_mm=(0.7, 1.4),
                 n=200, progress=None, draws=None) -> dict:
    """Stability lobes over speed × thickness; stable side shaded, paper speeds marked.

    ``draws``: parameter sets sampled from a fit's distribution (nip_twin.fit): the fraction
    of them unstable at each point is drawn as the uncertain boundary (dashed: 5 % and 95 %
    unstable) and returned as ``unstable_probability``."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    v = np.linspace(*speeds_mpm, n)
    s = np.linspace(*thickness_mm, n)
    counts = stability_chart(params, v / 60, s * 1e-3, progress=progress)
    # the drawn regions and boundary from a grid of at least FINE_GRID per axis (the count is
    # exact and cheap: a fine grid keeps the boundary from showing the coarse grid's steps);
    # the JSON holds the n x n grid asked for
    if n < FINE_GRID:
        vd, sd = np.linspace(*speeds_mpm, FINE_GRID), np.linspace(*thickness_mm, FINE_GRID)
        drawn = stability_chart(params, vd / 60, sd * 1e-3)
    else:
        vd, sd, drawn = v, s, counts
    fig, ax = plt.subplots(figsize=(7, 4.8), dpi=120)
    ax.contourf(vd, sd, (drawn == 0).astype(float), levels=[-0.5, 0.5, 1.5], colors=["#f4b6b6", "#cfe8cf"])
    ax.contour(vd, sd, (drawn == 0).astype(float), levels=[0.5], colors="k", linewidths=0.7)
    handles = [Patch(color="#cfe8cf", label="stable"), Patch(color="#f4b6b6", label="unstable"),
               Line2D([], [], color="k", lw=0.7, label="stability boundary")]
    prob = None
    if draws:
        from .fit.predict import unstable_fraction

        prob = unstable_fraction(draws, v / 60, s * 1e-3)
        ax.contour(v, s, prob, levels=[0.05, 0.95], colors=["#1a5e1a", "#8b0000"], linewidths=0.8,
                   linestyles="--")
        handles += [Line2D([], [], color="#1a5e1a", ls="--", lw=0.8, label=f"5 % of {len(draws)} fitted draws unstable"),
                    Line2D([], [], color="#8b0000", ls="--", lw=0.8, label=f"95 % of {len(draws)} fitted draws unstable")]
    shown = [sp for sp in PAPER_SPEEDS_MPM if speeds_mpm[0] <= sp <= speeds_mpm[1]]
    label = {"transform": ax.get_xaxis_transform(), "ha": "center", "va": "top", "fontsize": 7,
             "bbox": {"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8}}
    # labels inside the frame at alternating heights; where the speeds are too close on this
    # axis for a label each (a wide speed range), one label for all
    apart = np.diff(shown).min() / (speeds_mpm[1] - speeds_mpm[0]) if len(shown) > 1 else 1.0
    for i, sp in enumerate(shown):
        ax.axvline(sp, color="#335", lw=0.8, ls="--")
        if apart >= 0.04:
            ax.text(sp, 0.985 - 0.045 * (i % 2), f"{sp:g}", **label)
    if shown and apart < 0.04:
        ax.text(np.mean(shown), 0.985, f"{shown[0]:g}-{shown[-1]:g}", **label)
    if shown:
        handles.append(Line2D([], [], color="#335", lw=0.8, ls="--", label="the paper's speeds [m/min]"))
    ax.axhline(params.thickness_m * 1e3, color="#777", lw=0.6)
    handles.append(Line2D([], [], color="#777", lw=0.6, label=f"s = {params.thickness_m * 1e3:g} mm (parameters)"))
    ax.set_xlabel("speed [m/min]")
    ax.set_ylabel("cover thickness s [mm]")
    ax.set_title(f"Stability chart (hold {params.hold})", fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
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
    warning = aliasing_warning(params, v)
    if warning:
        out["aliasing_warning"] = warning
    return out


def aliasing_warning(params: NipParameters, speeds_mpm) -> str:
    """'' or why the speed grid is too coarse for the lobes: neighbouring lobes (k and k + 1
    waves of the nip mode per delay, f τ = k with τ = L / v) are Δv ≈ v² / (f L) apart, so a
    grid step above half of that at the slowest speed draws false islands there."""
    v = np.asarray(speeds_mpm, dtype=float) / 60.0
    if v.size < 2:
        return ""
    f = params.derived()["nip_mode_frequency_Hz"]
    step = float(np.max(np.diff(v)))
    spacing = v.min() ** 2 / (f * params.cover_circumference_m)
    if step <= 0.5 * spacing:
        return ""
    ok = float(np.sqrt(2 * step * f * params.cover_circumference_m))   # slowest speed resolved [m/s]
    return (f"the speed grid step {step * 60:.3g} m/min is more than half the lobe spacing "
            f"v²/(f L) = {spacing * 60:.3g} m/min at {v.min() * 60:g} m/min: below about {ok * 60:.0f} m/min "
            "the chart shows grid aliasing (false islands), not lobes; use a larger --n or a narrower "
            "--speed-range-mpm")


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
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=120)
    for color, (v, d) in zip(("C0", "C1", "C2", "C3", "C4"), diagrams.items()):
        _draw_diagram(ax, d, color, f"{v:g} m/min, τ = {d.delay_s:.4f} s")
    ax.set_xlabel("cover thickness s [mm]")
    ax.set_ylabel("amplitude of x1 [mm]")
    ax.set_ylim(0, None)
    # beside the axes: no data hidden, and no "best"-placement search over the orbits' many points
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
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
    fig, axes = plt.subplots(len(speeds_mpm), 3, figsize=(10, 2.0 * len(speeds_mpm) + 0.6), dpi=110,
                             layout="constrained")
    data = []
    for row, v in zip(np.atleast_2d(axes), speeds_mpm):
        q = params.with_values(speed_mpm=float(v))
        r = simulate(q, duration_s, kick_m=kick_m, record_every=10)
        row[0].plot(r.t, r.x1 * 1e6, lw=0.5)
        row[0].set_title(f"{v:g} m/min", loc="left", fontsize=8)
        row[0].set_ylabel("x1 [µm]", fontsize=8)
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
    np.atleast_2d(axes)[-1][2].set_xlabel("contact half-width a [mm]")
    fig.suptitle(f"Time histories at s = {params.thickness_m * 1e3:g} mm from a {kick_m * 1e6:g} µm kick "
                 "(right: force vs contact half-width over the last 2 s, or the whole run if it decayed)",
                 fontsize=9)
    try:
        save_figure(fig, out)
    finally:
        plt.close(fig)
    return {"thickness_m": params.thickness_m, "duration_s": duration_s, "runs": data}


def write_json(path: Path, data: dict) -> None:
    write_text(path, dumps(data, indent=1))
